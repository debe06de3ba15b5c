"""``export.py``: the public import path of the glTF and weight-file writers and readers.

The formats themselves are tested in test_gltf.py and test_weightfiles.py.
"""

from __future__ import annotations

from falloff.engine import _files
from falloff.engine import export as X
from falloff.engine.io import gltf, weightfiles


def test_every_export_name_is_the_implementation_itself():
    homes = (gltf, weightfiles, _files)
    for name in X.__all__:
        (home,) = [m for m in homes if name in vars(m)]
        assert getattr(X, name) is getattr(home, name), name
    # Every public writer and reader of both formats is reachable from here.
    for m in (gltf, weightfiles):
        public = {n for n, f in vars(m).items() if n.startswith(("read_", "write_")) and f.__module__ == m.__name__}
        assert public <= set(X.__all__), public - set(X.__all__)
