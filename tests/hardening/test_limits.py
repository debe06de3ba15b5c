"""Resource limits: bombs allocate nothing, huge counts terminate, long values make short messages.

Memory is measured in a fresh interpreter (:func:`tests.processes.child`): what the hostile part
allocates, from a peak reset after the baseline is in memory (issue 14 items 1, 3, 7, 14).
"""

from __future__ import annotations

import os
import sqlite3

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Mesh, ProjectFileError, Rig, export
from falloff.engine.cli import main
from falloff.engine.errors import MAX_MESSAGE
from falloff.engine.palette import PALETTE, default_color

from ..geometry import grid
from ..processes import child, deadline
from . import corpus as C

# --------------------------------------------------------------------------- bombs (items 1, 7)


def test_schema_bombs_allocate_nothing(tmp_path):
    """Item 1: the generated-column and unkeyed-zeroblob files fail at once, in bounded memory.

    Before the fix the first made Rig.open use 2.1 GB, the second took 77 s and a MemoryError.
    Measured in a fresh interpreter (its peak resident memory), against the same open of a
    sound project as the baseline.
    """
    bombs = []
    for sub, build in (("g", C.generated_vertices), ("u", C.unkeyed_deformers)):
        (tmp_path / sub).mkdir()
        bombs.append(str(build(tmp_path / sub)))
    assert all(os.path.getsize(b) < 200_000 for b in bombs)
    good = C.base_project(tmp_path)
    res = child(
        """
        import json, sys
        from falloff.engine import Rig, ProjectFileError
        Rig.open(sys.argv[1])
        _reset_peak()
        _out = {}
        for p in sys.argv[2:]:
            try:
                Rig.open(p)
                _out[p] = "opened"
            except ProjectFileError as exc:
                _out[p] = "refused"
        """,
        str(good),
        *bombs,
    )
    assert [res[b] for b in bombs] == ["refused", "refused"]
    # a 1 GB zeroblob (or 9e8 per row) was never built: opening both bombs adds next to nothing
    assert res["grew_mb"] < 150, res


def test_declared_size_bombs_fail_before_allocating(tmp_path):
    """Item 7: npz, JSON, Maya XML and ASCII PLY that declare far more than they hold.

    Before: the npz used 6.3 GB for 17 s, JSON raised MemoryError, the Maya file asked for 30 GiB.
    Run in a fresh interpreter; its peak resident memory is the measurement.
    """
    files = [C.npz_bomb(tmp_path), C.json_bomb(tmp_path), C.maya_bomb(tmp_path), C.ply_bomb(tmp_path)]
    assert all(f.stat().st_size < 1 << 20 for f in files)
    res = child(
        """
        import json, sys
        from falloff.engine import Mesh, export
        from falloff.engine.errors import FalloffError
        _reset_peak()
        _out = {}
        for p in sys.argv[1:]:
            try:
                if p.endswith(".ply"):
                    Mesh.load(p)
                else:
                    export.read_weights(p)
                    export.read_weights(p, n_vertices=36)
                _out[p] = "read"
            except FalloffError as exc:
                _out[p] = type(exc).__name__ + ": " + str(exc)
            except MemoryError:
                _out[p] = "MemoryError"
        """,
        *map(str, files),
    )
    for f in files:
        assert res[str(f)].split(":")[0] in ("ExportError", "MeshFileError", "WeightsFileError"), res[str(f)]
    assert res["grew_mb"] < 150, res  # the bombs declared 6.3 GB, 30 GiB and more


# -------------------------------------------------------------- thousands of deformers (item 3)


def test_colours_for_thousands_of_deformers_terminate_and_stay_distinct():
    """Item 3: past ~2,760 deformers the golden-ratio hues repeat in 8 bits and the loop never ended."""
    v, f, _, _ = grid(3, 3)
    with deadline(120):
        rig = Rig(Mesh(v, f), [Deformer(f"d{k}") for k in range(3000)])
    assert len(set(rig.colors)) == 3000 and rig.colors[: len(PALETTE)] == list(PALETTE)
    # Every 8-bit golden hue taken: the next colour still comes, and is new.
    golden = [default_color(k, PALETTE) for k in range(8)]
    taken = set(rig.colors) | set(golden)
    c = default_color(3000, taken)
    assert c not in taken and len(c) == 7


def test_weights_json_with_thousands_of_columns_imports(tmp_path):
    """Item 3: a weights file of 2,800 columns imported with create=True hung the same way."""
    rig = C.base_rig()
    names = [f"j{k}" for k in range(2800)]
    export.write_json(tmp_path / "w.json", np.full((36, len(names)), 0.25), names)
    with deadline(120):
        rig.import_weights(tmp_path / "w.json", create=True)
    assert len(rig) == 2802 and len(set(rig.colors)) == 2802


# --------------------------------------------------------------------- message length (item 14)


def test_error_messages_cut_long_values(tmp_path, capsys):
    """Item 14: a 50 MB field gave a 200 MB message; ``falloff bake`` printed 100 MB."""
    huge = "x" * 50_000_000
    with pytest.raises(FalloffError) as info:
        Deformer("a", metric=huge)
    assert len(str(info.value)) <= MAX_MESSAGE + 10
    rig = C.base_rig()
    for call in (lambda: rig.set_color("a", huge), lambda: rig.rename("a", "b"), lambda: rig.index(huge)):
        with pytest.raises(FalloffError) as info:
            call()
        assert len(str(info.value)) <= MAX_MESSAGE + 10
    p = C.base_project(tmp_path)
    con = sqlite3.connect(p)
    con.execute("UPDATE deformers SET spec = json_set(spec, '$.metric', ?) WHERE ord = 0", ("m" * 5_000_000,))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    assert len(str(info.value)) <= MAX_MESSAGE + 10 and "characters]" in str(info.value)
    assert main(["bake", str(p), "--out", str(tmp_path / "o"), "-q"]) == 1
    cap = capsys.readouterr()
    assert len(cap.out) + len(cap.err) < 5000
