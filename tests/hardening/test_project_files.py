"""Hostile and corrupted project files: a clear ProjectFileError, no code run, nothing written.

Wrong types, huge declared sizes, SQL-like strings, a future schema, any schema object falloff
did not write (issue 14 item 1), pickle payloads, truncation, files that are not projects, and
cached weights or masks that do not fit (items 22, 23). Each error names the file; opening never
writes it; a save does not blindly replace a file that is not a falloff project.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import FalloffError, ProjectFileError, Rig, store
from falloff.engine.io import schema

from ..processes import REPO, deadline
from ..rigs import every_field_rig
from . import corpus as C


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("projects") / "base.falloff"
    C.controlled_rig().save(p)
    return p


def _dup_names(con):
    con.execute("ALTER TABLE deformers RENAME TO d2")
    con.execute("CREATE TABLE deformers AS SELECT * FROM d2")
    con.execute("DROP TABLE d2")
    con.execute("UPDATE deformers SET name='a', spec=json_set(spec,'$.name','a') WHERE ord=1")


def _view(con):
    con.execute("ALTER TABLE deformers RENAME TO d2")
    con.execute(
        "CREATE VIEW deformers AS SELECT ord, name, load_extension('/tmp/evil') AS spec, color, hidden, locked, "
        "fingerprint, n_weights, weights FROM d2"
    )


def _many(con):
    con.executemany(
        "INSERT INTO deformers SELECT ?, ?, json_set(spec,'$.name',?), color, hidden, locked, fingerprint, "
        "n_weights, weights FROM deformers WHERE ord=0",
        [(i, f"n{i}", f"n{i}") for i in range(2, 600)],
    )


PICKLE_PAYLOAD = b"cos\nsystem\n(S'touch /tmp/falloff-pwned'\ntR."


SPEC = "UPDATE deformers SET spec=json_set(spec, ?, json(?)) WHERE ord=0"


HOSTILE = {
    # (sql or callable, params, words in the error; None: opens, documented)
    "future-schema": ("UPDATE meta SET value='99' WHERE key='schema_version'", (), ("newer", "upgrade")),
    "schema-not-a-number": ("UPDATE meta SET value='x' WHERE key='schema_version'", (), ("not a number",)),
    "schema-huge": ("UPDATE meta SET value='9999999999999999999999' WHERE key='schema_version'", (), ("newer",)),
    "schema-zero": ("UPDATE meta SET value='0' WHERE key='schema_version'", (), ("invalid schema",)),
    "not-our-format": ("UPDATE meta SET value='other' WHERE key='format'", (), ("not a falloff project",)),
    "no-meta": ("DROP TABLE meta", (), ("not a falloff project",)),
    "huge-vertex-count": ("UPDATE mesh SET n_vertices=4000000000000", (), ("more than falloff reads",)),
    "huge-face-count": ("UPDATE mesh SET n_faces=9223372036854775807", (), ("more than falloff reads",)),
    "negative-count": ("UPDATE mesh SET n_vertices=-5", (), ("invalid declared size",)),
    "count-is-text": ("UPDATE mesh SET n_vertices='abc'", (), ("invalid declared size",)),
    "count-is-real": ("UPDATE mesh SET n_vertices=3.5", (), ("invalid declared size",)),
    "vertices-text": ("UPDATE mesh SET vertices='hello'", (), ("not a binary blob",)),
    "vertices-short": ("UPDATE mesh SET vertices=zeroblob(10)", (), ("should hold", "damaged")),
    "vertices-nan": (
        "UPDATE mesh SET vertices=?", (np.full((36, 3), np.nan).tobytes(),), ("stored mesh is invalid", "nan")
    ),
    "faces-out-of-range": (
        "UPDATE mesh SET faces=?", (np.full((50, 3), 99, np.int64).tobytes(),), ("stored mesh is invalid", "vertex 99")
    ),
    "vertices-pickle": ("UPDATE mesh SET vertices=?", (PICKLE_PAYLOAD,), ("should hold",)),
    "weights-pickle": ("UPDATE deformers SET weights=? WHERE ord=0", (PICKLE_PAYLOAD,), ("should hold",)),
    "spec-pickle": ("UPDATE deformers SET spec=? WHERE ord=0", (PICKLE_PAYLOAD.decode(),), ("cannot be read",)),
    "name-huge": ("UPDATE deformers SET name=? WHERE ord=0", ("x" * 2_000_000,), ("characters long",)),
    "spec-not-json": ("UPDATE deformers SET spec='{not json' WHERE ord=0", (), ("cannot be read",)),
    "spec-a-list": ("UPDATE deformers SET spec='[1,2]' WHERE ord=0", (), ("cannot be read",)),
    "spec-deeply-nested": ("UPDATE deformers SET spec=? WHERE ord=0", ("[" * 100000 + "]" * 100000,), ("deformer",)),
    "focal-index-huge": (SPEC, ("$.focal", "[99999999999]"), ("99999999999", "0..35")),
    "focal-strings": (SPEC, ("$.focal", '["a"]'), ("integers",)),
    "focal-nested": (SPEC, ("$.focal", "[[1,2],[3]]"), ("deformer 'a'",)),
    "focal-object": (SPEC, ("$.focal", '{"a":1}'), ("integers",)),
    "focal-fractional": (SPEC, ("$.focal", "[1.5]"), ("integers",)),
    "metric-shell": (SPEC, ("$.metric", '"rm -rf /"'), ("unknown metric",)),
    "metric-number": (SPEC, ("$.metric", "3"), ("unknown metric",)),
    "warp-one-point": (SPEC, ("$.warp", '{"kind":"custom","points":[[0,5]]}'), ("warp",)),
    "warp-string": (SPEC, ("$.warp", '"x"'), ("warp",)),
    "warp-eval": (SPEC, ("$.warp", '{"kind":"__import__(\'os\')"}'), ("unknown warp",)),
    "limit-string": (SPEC, ("$.max_weight", '"x"'), ("deformer 'a'",)),
    "limit-list": (SPEC, ("$.max_weight", "[1]"), ("deformer 'a'",)),
    "limit-out-of-range": (SPEC, ("$.max_weight", "7"), ("max_weight",)),
    "name-not-text": (SPEC, ("$.name", "5"), ("name",)),
    "row-name-differs": (SPEC, ("$.name", '"zzz"'), ("describes",)),
    "offsets-strings": (SPEC, ("$.offsets", '[[1],["x"]]'), ("deformer 'a'",)),
    "offsets-three-lists": (SPEC, ("$.offsets", "[[1],[2],[3]]"), ("offsets",)),
    "offsets-out-of-range": (SPEC, ("$.offsets", "[[1000],[0.5]]"), ("1000",)),
    "overrides-out-of-range": (SPEC, ("$.overrides", "[[1000],[0.5]]"), ("1000",)),
    "position-two-numbers": (SPEC, ("$.position", "[1,2]"), ("position",)),
    "control-unknown": (SPEC, ("$.control", '{"kind":"__import__"}'), ("unknown control",)),
    "control-string": (SPEC, ("$.control", '"os.system"'), ("control",)),
    "control-bad-matrix": (SPEC, ("$.control", '{"kind":"matrix","matrix":"x"}'), ("matrix",)),
    "control-huge-lattice": (SPEC, ("$.control", '{"kind":"lattice","shape":[100000,100000,100000]}'), ("lattice",)),
    "weights-text": ("UPDATE deformers SET weights='x' WHERE ord=0", (), ("not a binary blob",)),
    "weights-short": ("UPDATE deformers SET weights=zeroblob(8) WHERE ord=0", (), ("should hold",)),
    "weight-count-wrong": ("UPDATE deformers SET n_weights=3 WHERE ord=0", (), ("3 weights for 36",)),
    "hidden-2": ("UPDATE deformers SET hidden=2 WHERE ord=0", (), ("expected 0 or 1",)),
    "hidden-text": ("UPDATE deformers SET hidden='yes' WHERE ord=0", (), ("expected 0 or 1",)),
    "colour-not-a-colour": ("UPDATE deformers SET color='red; DROP TABLE mesh' WHERE ord=0", (), ("colour",)),
    "colour-blob": ("UPDATE deformers SET color=x'00ff' WHERE ord=0", (), ("colour must be text",)),
    # only a deformers table without UNIQUE(name) can hold two equal names: the schema check refuses it
    "duplicate-names": (_dup_names, (), ("table 'deformers' whose definition is not the one falloff writes",)),
    "blend-unknown": ("UPDATE rig SET blend='x'", (), ("unknown blend mode",)),
    "blend-blob": ("UPDATE rig SET blend=x'00'", (), ("must be text",)),
    "name-not-utf8": ("UPDATE deformers SET name=CAST(x'ff8b41' AS TEXT) WHERE ord=0", (), ("damaged", "utf-8")),
    "format-not-utf8": ("UPDATE meta SET value=CAST(x'c3' AS TEXT) WHERE key='format'", (), ("damaged", "utf-8")),
    "no-mesh-row": ("DELETE FROM mesh", (), ("0 mesh rows",)),
    "no-deformers-table": ("DROP TABLE deformers", (), ("lacks the deformers",)),
    "view-instead-of-table": (_view, (), ("lacks the deformers",)),
    # documented results: these open
    "sql-like-name": (
        "UPDATE deformers SET name=?, spec=json_set(spec,'$.name',?) WHERE ord=0",
        ("a'); DROP TABLE mesh; --",) * 2,
        None,
    ),
    "unicode-and-nul-name": (
        "UPDATE deformers SET name=?, spec=json_set(spec,'$.name',?) WHERE ord=0",
        ("brow \u202e\x00 😀",) * 2,
        None,
    ),
    "weights-nan-recomputed": ("UPDATE deformers SET weights=? WHERE ord=0", (np.full(36, np.nan).tobytes(),), None),
    "weights-above-1-recomputed": ("UPDATE deformers SET weights=? WHERE ord=0", (np.full(36, 5.0).tobytes(),), None),
    # a trigger or an extra table: C.SQL_CASES, test_schema_must_be_exactly_the_writers
    "600-deformers": (_many, (), None),
    "5000-meta-rows": (
        lambda c: c.executemany("INSERT INTO meta VALUES (?,?)", [(f"k{i}", "v") for i in range(5000)]),
        (),
        None,
    ),
}


@pytest.mark.parametrize("case", list(HOSTILE), ids=list(HOSTILE))
def test_hostile_project_files(base, tmp_path, case):
    sql, params, words = HOSTILE[case]
    p = tmp_path / "x.falloff"
    shutil.copy(base, p)
    con = sqlite3.connect(p)
    if callable(sql):
        sql(con)
    else:
        con.execute(sql, params)
    con.commit()
    con.close()
    before = p.read_bytes()
    if words is None:
        rig = Rig.open(p)
        W = rig.weights()
        assert np.isfinite(W).all() and W.min() >= 0 and W.max() <= 1
        if case.startswith("weights-"):
            ref = C.controlled_rig().raw_weights()
            assert np.allclose(rig.raw_weights(), ref)  # bad stored weights are recomputed, not used
        if case == "sql-like-name":
            assert rig.names[0] == "a'); DROP TABLE mesh; --"
            rig.save(p)  # and round-trips
            assert Rig.open(p).names[0] == "a'); DROP TABLE mesh; --"
    else:
        with pytest.raises(ProjectFileError) as info:
            Rig.open(p)
        assert isinstance(info.value, OSError)  # what callers of a file-opening function catch
        msg = str(info.value).lower()
        assert str(p).lower() in msg  # says which file
        for w in words:
            assert w.lower() in msg, (w, msg)
        assert p.read_bytes() == before  # opening never writes
    assert not os.path.exists("/tmp/falloff-pwned")


def test_raw_bytes_that_are_not_utf8(base, tmp_path):
    # Found by atheris: a non-UTF-8 byte in a text the opener reads escaped as UnicodeDecodeError.
    p = tmp_path / "x.falloff"
    data = base.read_bytes()
    assert data.count(b"falloff-project") == 1
    p.write_bytes(data.replace(b"falloff-project", b"falloff-proj\x8bct"))
    with pytest.raises(ProjectFileError, match="damaged"):
        Rig.open(p)
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        C.controlled_rig().save(p)  # and a save does not replace it blindly


@pytest.mark.parametrize(
    "content, words",
    [
        (b"", ("empty",)),
        (b"SQLite format 3\x00" + b"\x00" * 20, ("truncated",)),
        (b"PK\x03\x04 a zip file" * 20, ("not an sqlite database",)),
        (b"\x80\x04\x95" + PICKLE_PAYLOAD * 30, ("not an sqlite database",)),
    ],
    ids=["empty", "truncated-header", "zip", "pickle-file"],
)
def test_files_that_are_not_projects(tmp_path, content, words):
    p = tmp_path / "x.falloff"
    p.write_bytes(content)
    with pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    for w in words:
        assert w in str(info.value).lower()


def test_truncated_project_at_every_page(base, tmp_path):
    data = base.read_bytes()
    page = 4096 if len(data) % 4096 == 0 else 512
    p = tmp_path / "t.falloff"
    # every page boundary (the last page missing too), every 997 bytes, inside the 100-byte header,
    # the first 5 KB and half the file
    cuts = sorted({*range(0, len(data), page), *range(100, len(data), 997), 50, 5000, len(data) // 2})
    for cut in cuts:
        p.write_bytes(data[:cut])
        with pytest.raises(ProjectFileError) as info:
            Rig.open(p)
        msg = str(info.value)
        assert str(p) in msg and ("empty" if cut == 0 else "truncated") in msg, (cut, msg)


def test_engine_never_uses_pickle():
    files = sorted((REPO / "engine").rglob("*.py"))  # the io/, bake/ and controls/ packages too
    names = {p.relative_to(REPO / "engine").as_posix() for p in files}
    assert {"store.py", "export.py", "rig.py", "controls/__init__.py", "bake/item.py", "io/project.py"} <= names
    for f in files:
        text = f.read_text()
        assert "import pickle" not in text and "allow_pickle=True" not in text, f
        assert "eval(" not in text.replace("evaluate(", "").replace(".eval(", ""), f

# ------------------------------------------------------------------ damaged files (every saved field)


@pytest.fixture(scope="module")
def every_field_project(tmp_path_factory) -> Path:
    """tests/rigs.every_field_rig() saved: the four kinds of control, limits, corrections, flags."""
    p = tmp_path_factory.mktemp("every") / "face.falloff"
    every_field_rig().save(p)
    return p


# Damage of the kinds a disk, a copy or an edit by hand makes, as (mutation, regex in the error).
def _sql(*statements):
    def mutate(path: Path) -> None:
        con = sqlite3.connect(path)
        for s in statements:
            con.execute(s)
        con.commit()
        con.close()

    return mutate


def _bytes(fn):
    def mutate(path: Path) -> None:
        path.write_bytes(fn(path.read_bytes()))

    return mutate


def _other_sqlite(path: Path) -> None:
    path.unlink()
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE songs (title TEXT)")
    con.commit()
    con.close()


def _corrupt_schema_page(data: bytes) -> bytes:
    b = bytearray(data)
    b[100:1000] = os.urandom(900)
    return bytes(b)


DAMAGED = {
    "text": (_bytes(lambda b: b"hello, this is a text file\n" * 10), "not an SQLite"),
    "odd size": (_bytes(lambda b: b + b"xyz"), "truncated or damaged"),
    "schema page garbage": (_bytes(_corrupt_schema_page), "damaged|not a falloff"),
    "other sqlite": (_other_sqlite, "not a falloff project"),
    "missing table": (_sql("DROP TABLE blended"), "lacks the blended"),
    "negative size": (_sql("UPDATE mesh SET n_faces = -3"), "invalid declared size"),
    "two mesh rows": (  # only a table of another definition can hold two: refused by the schema check
        _sql(
            "DROP TABLE mesh",
            "CREATE TABLE mesh (id, name, n_vertices, n_faces, vertices, faces)",
            "INSERT INTO mesh VALUES (0, 'a', 0, 0, x'', x'')",
            "INSERT INTO mesh VALUES (1, 'b', 0, 0, x'', x'')",
        ),
        "table 'mesh' whose definition is not the one falloff writes",
    ),
    "spec wrong types": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "focal": "abc"}' WHERE ord = 0"""),
        "cannot be read|malformed",
    ),
    "duplicate names": (
        _sql("UPDATE deformers SET spec = replace(spec, '\"right\"', '\"left1\"'), name = 'x' WHERE name = 'right'"),
        "describes|cannot be added",
    ),
    "spec index out of range": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "falloff": [0, 63]}'
                                       WHERE ord = 0"""),
        "mesh has vertices 0..62",
    ),
    "text not utf-8": (_sql("UPDATE mesh SET name = CAST(x'FFFE' AS TEXT)"), "damaged"),
}


@pytest.mark.parametrize("case", list(DAMAGED), ids=list(DAMAGED))
def test_broken_files_give_clear_errors(every_field_project, tmp_path, case):
    mutate, match = DAMAGED[case]
    path = tmp_path / "broken.falloff"
    path.write_bytes(every_field_project.read_bytes())
    mutate(path)
    with pytest.raises(ProjectFileError, match=match) as info:
        Rig.open(path)
    assert isinstance(info.value, FalloffError) and isinstance(info.value, OSError)
    assert str(path) in str(info.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ProjectFileError, match="no such project file"):
        Rig.open(tmp_path / "nope.falloff")
    with pytest.raises(ProjectFileError, match="folder"):
        Rig.open(tmp_path)


# -------------------------------------------------- the schema is exactly the writer's (item 1)


# What the error names, where a case's message is pinned down further.
SCHEMA_WORDS = {"trigger": "trigger 't'", "extra-table": "table 'evil' which falloff never writes"}


@pytest.mark.parametrize("case", list(C.SQL_CASES))
def test_schema_must_be_exactly_the_writers(tmp_path, case):
    """Item 1: any schema object falloff did not write is refused before a row is read."""
    p = C.SQL_CASES[case](tmp_path)
    before = p.read_bytes()
    with deadline(), pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    msg = str(info.value)
    assert str(p) in msg and ("falloff writes" in msg or "falloff never writes" in msg or "lacks" in msg), msg
    assert SCHEMA_WORDS.get(case, "") in msg, msg
    assert p.read_bytes() == before  # opening never writes
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        C.base_rig().save(p)  # a save does not blindly replace a file that is not ours


def test_a_value_can_never_be_longer_than_the_file(tmp_path):
    """Item 1: SQLITE_LIMIT_LENGTH is the file's size, so no value read can make a bigger one."""
    p = C.base_project(tmp_path)
    con = schema.connect_ro(str(p), schema.check_header(str(p)))
    try:
        limit = con.getlimit(sqlite3.SQLITE_LIMIT_LENGTH)
        assert limit <= max(1 << 16, p.stat().st_size)
        with pytest.raises(sqlite3.DataError):
            con.execute("SELECT zeroblob(?)", (limit + 1,)).fetchone()
    finally:
        con.close()


def test_values_adding_up_to_more_than_the_file_are_refused(tmp_path):
    """Item 1: the cell budget (lengths from record headers) against the file's size."""
    p = C.base_project(tmp_path)
    size = schema.check_header(str(p))
    con = schema.connect_ro(str(p), size)
    try:
        schema.check_cells(con, str(p), size)  # a sound file fits in itself
        with pytest.raises(ProjectFileError, match="values add up to"):
            schema.check_cells(con, str(p), 1000)  # as if its cells shared pages
    finally:
        con.close()


# ------------------------------------------------------ cached weights and masks (items 22, 23)


def _set_spec(p: Path, change) -> None:
    con = sqlite3.connect(p)
    spec = json.loads(con.execute("SELECT spec FROM deformers WHERE ord = 0").fetchone()[0])
    change(spec)
    con.execute("UPDATE deformers SET spec = ? WHERE ord = 0", (json.dumps(spec),))
    con.commit()
    con.close()


def test_tampered_cached_weights_are_recomputed(tmp_path):
    """Item 22: weights whose checksum fails are not trusted, even with a matching fingerprint."""
    rig = C.base_rig()
    p = tmp_path / "t.falloff"
    rig.save(p)
    want = rig.raw_weights()
    con = sqlite3.connect(p)
    w = np.frombuffer(con.execute("SELECT weights FROM deformers WHERE ord = 0").fetchone()[0], "<f8") * (2 / 3)
    assert abs(w.max() - 0.667) < 1e-3
    con.execute("UPDATE deformers SET weights = ? WHERE ord = 0", (w.astype("<f8").tobytes(),))
    con.commit()
    con.close()
    back = Rig.open(p)
    np.testing.assert_array_equal(back.raw_weights(), want)  # recomputed from the regions: max 1
    assert back.stats["computed"] == 1  # the tampered deformer only
    rig.save(tmp_path / "u.falloff")
    intact = Rig.open(tmp_path / "u.falloff")
    intact.raw_weights()
    assert intact.stats["computed"] == 0  # an intact cache is still used


def test_cached_weights_without_a_checksum_are_recomputed_once(tmp_path):
    """Item 22: a file saved before the checksum existed (fingerprint only) is recomputed, then sealed."""
    rig = C.base_rig()
    p = tmp_path / "old.falloff"
    rig.save(p)
    con = sqlite3.connect(p)
    con.execute("UPDATE deformers SET fingerprint = substr(fingerprint, 1, instr(fingerprint, ':') - 1)")
    con.commit()
    con.close()
    back = Rig.open(p)
    np.testing.assert_array_equal(back.raw_weights(), rig.raw_weights())
    assert back.stats["computed"] == 2
    back.save(p)
    again = Rig.open(p)
    again.raw_weights()
    assert again.stats["computed"] == 0


def test_tampered_blended_weights_fail_their_checksum(tmp_path):
    """Item 22: the blended matrix read without a Rig (store.read_blended) is checked too."""
    rig = C.base_rig()
    p = tmp_path / "b.falloff"
    rig.save(p)
    w, names = store.read_blended(p)
    np.testing.assert_array_equal(w, rig.weights())
    con = sqlite3.connect(p)
    con.execute("UPDATE blended SET weights = ?", ((w * 0.5).astype("<f8").tobytes(),))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="fail their checksum"):
        store.read_blended(p)
    np.testing.assert_array_equal(Rig.open(p).weights(), rig.weights())  # the rig recomputes them


def test_a_stored_mask_of_the_wrong_length_fails_at_open(tmp_path):
    """Item 23: a bool mask of 5 entries for 36 vertices failed only at the first weights()."""
    p = C.base_project(tmp_path)
    _set_spec(p, lambda s: s.update(focal=[True, False, True, False, False]))
    with pytest.raises(ProjectFileError, match="does not fit the mesh.*5 entries"):
        Rig.open(p)
