"""Warp-curve editor state: presets, dragging (live and final), adding and removing points."""

from __future__ import annotations

import numpy as np
from falloff.engine import Warp
from falloff.widget import colors as C
from falloff.widget.curve import WarpCurveEditor, sanitize_points


def recorder():
    calls = []
    return calls, lambda warp, final: calls.append((warp, final))


def test_sanitize_points_keeps_a_valid_polygon():
    p = sanitize_points([[0.2, -0.5], [0.9, 0.5], [0.4, 0.7], [0.7, 1.5]], "custom")
    assert p[0, 0] == 0.0 and p[-1, 0] == 1.0
    assert np.all(np.diff(p[:, 0]) > 0)
    assert p.min() >= 0.0 and p.max() <= 1.0
    Warp.custom(p)  # accepted by the engine


def test_presets_and_points():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)
    assert ed.warp() == Warp.cubic() and not ed.editable
    # the cubic shows draggable points on the curve too
    np.testing.assert_allclose(ed.handles.x, [0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_allclose(ed.handles.y, Warp.cubic()(np.array([0, 0.25, 0.5, 0.75, 1])))
    ed.preset.value = "bspline"  # what clicking the preset button does
    assert calls[-1] == (Warp.bspline(Warp.default_points("bspline")), True)
    assert ed.editable and len(ed.handles.x) == 4
    np.testing.assert_allclose(ed.polygon.x, Warp.default_points("bspline")[:, 0])
    # the drawn curve is the engine's warp
    np.testing.assert_allclose(ed.line.y, Warp.bspline(Warp.default_points("bspline"))(np.asarray(ed.line.x)))


def test_drag_is_live_then_final():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)
    ed.set_preset("custom")
    calls.clear()
    # a bqplot drag updates x/y on the Scatter while the mouse moves (update_on_move)
    x, y = np.array(ed.handles.x), np.array(ed.handles.y)
    y[2] = 0.2
    with ed.handles.hold_sync():
        ed.handles.x, ed.handles.y = x, y
    assert calls and calls[-1][1] is False
    assert calls[-1][0].kind == "custom" and calls[-1][0].points[2, 1] == 0.2
    assert ed.last_touched == 2
    ed.end_drag()
    assert calls[-1][1] is True
    # dragging a point past its neighbour keeps the order
    ed.drag_point(1, 0.9, 0.5)
    assert np.all(np.diff(ed.points[:, 0]) > 0)


def test_a_drag_event_moves_the_point_before_the_xy_sync():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)  # cubic: the drag makes it custom through its points
    cubic = Warp.cubic()(np.array([0, 0.25, 0.5, 0.75, 1]))
    # what the browser sends on each drag step: bqplot's custom "drag" message, point in data units
    ed.handles._handle_custom_msgs(None, {"event": "drag", "point": {"x": 0.5, "y": 0.8}, "index": 2})
    assert ed.kind == "custom" and calls and calls[-1][1] is False
    np.testing.assert_allclose(ed.points[:, 1], [0, cubic[1], 0.8, max(cubic[3], 0.8), 1])
    assert calls[-1][0] == Warp.custom(ed.points)
    n = len(calls)
    # the x/y sync of the same step arrives later: nothing new to do
    with ed.handles.hold_sync():
        ed.handles.x, ed.handles.y = ed.points[:, 0], ed.points[:, 1]
    assert len(calls) == n


def test_a_late_xy_sync_never_undoes_the_push_of_the_dragged_point():
    ed = WarpCurveEditor()
    ed.set_preset("custom")  # y = 0, 0.1, 0.5, 0.9, 1
    ed.drag_point(3, 0.75, 0.2)  # a drag step: point 3 pushes points 1 and 2 down to 0.2
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.1, 0.2, 0.2, 1])
    # the browser's x/y sync of a later step still shows point 2 where it was before the push
    with ed.handles.hold_sync():
        ed.handles.x, ed.handles.y = ed.points[:, 0], [0, 0.1, 0.5, 0.15, 1]
    # point 3 is the one being dragged: it goes to 0.15 and keeps its neighbours below it
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.1, 0.15, 0.15, 1])
    assert ed.last_touched == 3


def test_a_late_xy_sync_with_the_dragged_point_in_place_changes_nothing():
    # The CI race: the drag events put point 3 at 0.15 (pushing 1 and 2 down); then a sync that
    # agrees on point 3 but still holds point 2 at its old 0.5. Applied whole, it made point 2 the
    # moved one and pulled point 3 back up to 0.5.
    ed = WarpCurveEditor()
    ed.set_preset("custom")  # y = 0, 0.1, 0.5, 0.9, 1
    ed.drag_point(3, 0.75, 0.15)
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.1, 0.15, 0.15, 1])
    with ed.handles.hold_sync():
        ed.handles.x, ed.handles.y = ed.points[:, 0], [0, 0.1, 0.5, 0.15, 1]
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.1, 0.15, 0.15, 1])
    assert ed.last_touched == 3


def test_add_and_remove_points():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)
    ed.set_preset("linear")
    ed.add_point()  # linear becomes custom with a point on the line
    assert ed.kind == "custom" and ed.preset.value == "custom"
    np.testing.assert_allclose(ed.points, [[0, 0], [0.5, 0.5], [1, 1]])
    ed.add_point()  # in the widest gap, on the current curve
    assert len(ed.points) == 4
    x_new = ed.points[ed.last_touched, 0]
    assert x_new in (0.25, 0.75)
    ed.remove_point()
    assert len(ed.points) == 3
    ed.remove_point()
    ed.remove_point()  # end points are never removed
    assert len(ed.points) == 2
    assert calls[-1][0] == ed.warp()


def test_set_warp_shows_without_notifying():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)
    w = Warp.custom([[0, 0], [0.3, 0.6], [1, 1]])
    ed.set_warp(w)
    assert calls == [] and ed.warp() == w and ed.preset.value == "custom"
    ed.set_enabled(False)
    assert ed.preset.disabled and not ed.handles.enable_move


def test_dragging_a_cubic_point_makes_it_custom_through_its_points():
    calls, cb = recorder()
    ed = WarpCurveEditor(on_change=cb)
    x, y = np.array(ed.handles.x), np.array(ed.handles.y)
    y[1] = 0.4  # the cubic's point at 0.25 (0.15625) dragged up
    with ed.handles.hold_sync():
        ed.handles.x, ed.handles.y = x, y
    assert ed.kind == "custom" and ed.preset.value == "custom"
    cubic = Warp.cubic()(np.array([0, 0.25, 0.5, 0.75, 1]))
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.4, cubic[2], cubic[3], 1])
    assert calls[-1][0] == Warp.custom(ed.points) and calls[-1][1] is False


def test_custom_stays_monotone_a_dragged_point_pushes_its_neighbours():
    ed = WarpCurveEditor()
    ed.set_preset("custom")  # y = 0, 0.1, 0.5, 0.9, 1
    ed.drag_point(1, 0.25, 0.7)
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.7, 0.7, 0.9, 1])
    ed.drag_point(3, 0.75, 0.2)
    np.testing.assert_allclose(ed.points[:, 1], [0, 0.2, 0.2, 0.2, 1])
    grid = np.linspace(0, 1, 201)
    assert np.all(np.diff(ed.warp()(grid)) >= -1e-12)


def test_warp_curve_drag_recomputes_live_and_is_one_step(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(ed.mesh.n_vertices))
    ed.rig.clear_history()
    ed.curve.preset.value = "custom"
    for y in (0.4, 0.3, 0.2):
        ed.curve.drag_point(2, 0.5, y, final=False)
        assert ed.rig["d"].warp.points[2, 1] == y  # the rig follows while dragging
    ed.curve.drag_point(2, 0.5, 0.2, final=True)  # the mouse released where it was
    assert ed.rig.history == ["warp d", "warp curve"]
    ed.wait()
    rgb = ed.viewport.last_colors
    assert ed.last_error is None
    np.testing.assert_allclose(rgb[220], C.FOCAL_RGB, atol=1e-6)
    # nothing is unaffected: the engine infers the edge from the falloff vertices farthest from
    # the focal one, and the regions view shows that stand-in
    d = np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1)
    far = int(np.argmax(d))
    np.testing.assert_allclose(rgb[far], C.UNAFFECTED_INFERRED_RGB, atol=1e-6)
    assert np.sum(np.all(np.isclose(rgb, C.FALLOFF_RGB, atol=1e-6), axis=1)) > 0.8 * ed.mesh.n_vertices
    ed.undo()
    assert ed.rig["d"].warp.kind == "custom" and ed.curve.warp() == ed.rig["d"].warp
