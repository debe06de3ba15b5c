"""``errors.py``: the error classes (each a FalloffError and the built-in it stands for) and the
clipping that keeps a quoted value from making a huge message."""

from __future__ import annotations

import inspect

import pytest
from falloff.engine import errors as E


def _error_classes() -> list[type[E.FalloffError]]:
    return [c for _, c in inspect.getmembers(E, inspect.isclass) if issubclass(c, E.FalloffError)]


def test_every_error_is_a_falloff_error_and_a_builtin():
    classes = _error_classes()
    assert len(classes) > 10 and E.FalloffError in classes
    for c in classes:
        if c is E.FalloffError:
            continue
        builtins = [b for b in c.__mro__ if b.__module__ == "builtins" and b not in (Exception, BaseException, object)]
        assert builtins, f"{c.__name__} derives from no built-in error"
        assert c.__doc__, c.__name__


@pytest.mark.parametrize(
    ("cls", "builtin"),
    [
        (E.RegionError, IndexError),
        (E.ProjectFileError, OSError),
        (E.MeshError, ValueError),
        (E.UnknownDeformerError, KeyError),
    ],
)
def test_generic_handlers_still_catch_them(cls, builtin):
    with pytest.raises(builtin):
        raise cls("x")


def test_unknown_deformer_error_reads_as_its_message():
    assert str(E.UnknownDeformerError("no deformer 'brow'; the rig has ['jaw']")) == (
        "no deformer 'brow'; the rig has ['jaw']"
    )  # KeyError alone would show it in quotes
    assert str(E.UnknownDeformerError()) == ""


def test_clip_cuts_the_middle_to_the_limit_and_says_how_long_it_was():
    assert E.clip("short", 200) == "short" and E.clip(12345, 5) == "12345"
    s = "a" * 300 + "MIDDLE" + "z" * 300
    for limit in (60, 200, 555):
        c = E.clip(s, limit)
        assert len(c) <= limit and "[606 characters]" in c, limit
        assert c.startswith("aaaaaaaa") and c.endswith("zzzzzzzz") and "MIDDLE" not in c
    assert E.clip(s, 606) == s
    assert E.clip(list(range(1000)), 100).startswith("[0, 1, 2")


def test_qclip_quotes_without_building_a_huge_repr():
    assert E.qclip("brow") == "'brow'" and E.qclip(None) == "None"
    huge = "x" * 50_000_000
    q = E.qclip(huge, 80)
    assert len(q) <= 80 and q.startswith("'xxx") and "characters]" in q

    class Hostile:
        def __repr__(self):
            raise RuntimeError("no")

    assert E.qclip(Hostile()) == "<Hostile>"


def test_every_message_is_at_most_max_message_long():
    for c in _error_classes():
        msg = str(c("name " + "n" * 5_000_000 + " end"))
        assert len(msg) <= E.MAX_MESSAGE and msg.startswith("name nnn") and msg.endswith("nnn end"), c.__name__
    assert str(E.RigError("ok")) == "ok"
