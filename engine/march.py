"""The surface front: fast marching over an intrinsic triangulation that tracks its sources.

:func:`march` settles vertices in order of distance; each carries its nearest source feature
(a point, or a boundary polyline segment) and its radii to it, and offers its neighbours the
updates listed in :mod:`falloff.engine.fmm`. The per-face geometry is in
:mod:`falloff.engine.unfolding`, the heap in :mod:`falloff.engine.frontier`.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

from .features import clear, drop, fan_angles, keep, real
from .frontier import seed, settled, touch
from .strips import strip_pull
from .unfolding import better, edge_length, enters_face, locate, nearest, polar, straight_line

_INF = np.inf
#: rays of a fan laid flat for a strip update (a half turn of faces; more is rare)
_RAYS = 8
#: a settled vertex whose other features (slots) improve is queued again to pass it on
_REQUEUE_SECOND = True
#: corners carrying adjacent polyline features place their shared end
_SHARED = True


@njit(cache=True, nogil=True)
def march(ptr, other, ln, orig, th, wg, peer, cs, wrap, nxt, prv, c2, hmax, hall, flat, sources,
           source_d, dist, off, sid, ra, pa, rb, pb, wv, ex, near, line, state, target, n_targets, limit, code, blocked,
           strips, xyz, fs_i, fs_f, le_ptr, le_other, le_len, le_th, le_fan, sec_f, sec_i, srow):
    """Run one front. Returns the settled vertex indices; their distances are left in ``dist``.

    ``state``: 0 far, 1 trial, 2 settled, 3 settled but queued again. Per vertex the front keeps
    its nearest feature: ``sid`` (a vertex index for a point, ``n + a * n + b`` for the polyline segment a-b),
    ``off`` (the distance at the point: a start offset, or a pseudo-source's own distance),
    the radii ``ra``, ``rb`` to the feature's points A and B (B = A for a point), and their
    angles ``pa``, ``pb`` in fan ``wv`` of the vertex, and ``near``: the corner its best path
    passed nearest (strips round it and round the two corners beside it in its fan are tried
    before it is settled; -1: none), and ``line``:
    whether its feature came from a boundary polyline (a segment, or the end one became; those
    fronts are not tried for strips: they cost an edit 1.3x, docs/DISTANCES.md). ``target``:
    vertices the caller needs; the march ends once ``n_targets`` of them are settled (0: run
    to ``limit`` or to the end). ``nxt``, ``prv``, ``c2``: fan order and strip bounds
    (:func:`falloff.engine.fans.incidences`); ``strips``: try strip updates (0: off, 1: round
    ``near`` only, 2: and round the corners beside it; 0 and 1 only to measure what they bring);
    ``xyz`` (n, 3): vertex positions (a strip never beats the straight line);
    ``fs_i``, ``fs_f``: boundary segments flipped away (:meth:`falloff.engine.seeding.FlippedEdges.starts`)
    and ``le_*``: the same per end vertex (:meth:`falloff.engine.seeding.FlippedEdges.ends`).
    """
    n = len(ptr) - 1
    seeds = np.sort(sources)
    heap, touched, n_touched = seed(sources, source_d, dist, state)
    for i in range(n_touched):
        v = touched[i]
        clear(sec_f, srow[v])
        off[v] = dist[v]
        sid[v] = v
        ex[v] = True
        near[v] = -1
        # an end of a polyline segment (another source one mesh edge away) is part of the line
        line[v] = False
        if dist[v] == 0.0:
            for j in range(ptr[v], ptr[v + 1]):
                for k in range(2):
                    if orig[j, k] and state[other[j, k]] != 0 and dist[other[j, k]] == 0.0:
                        line[v] = True
            for q in range(le_ptr[v], le_ptr[v + 1]):
                if state[le_other[q]] != 0 and dist[le_other[q]] == 0.0:
                    line[v] = True
        ra[v] = 0.0
        rb[v] = 0.0
        pa[v] = 0.0
        pb[v] = 0.0
        wv[v] = -1
    for i in range(len(fs_i)):
        # a segment of the source polyline that the intrinsic triangulation flipped away: the
        # far corner of each mesh face with it starts at its exact distance to it, carrying it
        c = fs_i[i, 0]
        if dist[fs_i[i, 1]] != 0.0 or dist[fs_i[i, 2]] != 0.0:
            continue
        if dist[c] == 0.0 and fs_i[i, 4] >= 0 and flat[fs_i[i, 4]] and fs_f[i, 0] > 0.0:
            # a source corner: the segment goes to its slots, to be offered on from its flat fan
            keep(sec_f, sec_i, srow[c], fs_f[i, 0], 0.0, fs_f[i, 1], fs_f[i, 3], fs_f[i, 2], fs_f[i, 4], fs_i[i, 3],
                 fs_i[i, 4], True, sid[c], n)
        if not fs_f[i, 0] < dist[c]:
            continue
        if state[c] == 0 and code[c] == blocked:
            continue
        if state[c] == 0:
            clear(sec_f, srow[c])
        touched, n_touched = touch(touched, n_touched, state, c)
        dist[c] = fs_f[i, 0]
        off[c] = 0.0
        sid[c] = fs_i[i, 3]
        ex[c] = True
        near[c] = -1
        line[c] = True
        ra[c] = fs_f[i, 1]
        rb[c] = fs_f[i, 2]
        pa[c] = fs_f[i, 3]
        pb[c] = fs_f[i, 4]
        wv[c] = fs_i[i, 4]
        heapq.heappush(heap, (dist[c], c))
    stop = limit + hall if limit < _INF else _INF
    # one fan laid flat at a time (strip_pull): cos, sin, length of each ray
    rc = np.empty(_RAYS)
    rs = np.empty(_RAYS)
    rl = np.empty(_RAYS)
    remaining = n_targets
    tmargin = 0.0
    reopened = False
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        s = state[v]
        if s == 2 or d > dist[v]:
            continue  # a stale entry (the vertex was queued again with a smaller distance)
        if strips >= 1 and near[v] >= 0 and sid[v] < n and d > 0.0 and s == 1:
            # Before v is settled: a straight line to its point feature across several faces of
            # the fan of the corner its best line passed nearest (a strip; engine/strips.py).
            c0 = near[v]
            cand = strip_pull(v, c0, d, xyz, ptr, other, ln, cs, c2, wg, peer, flat, nxt, prv, sid, off, ra, ex,
                              state, rc, rs, rl)
            for jn in range(ptr[v], ptr[v + 1] if strips >= 2 else ptr[v]):
                # and round the corners beside it in v's fan (the line may pass nearer those)
                cn = np.int64(other[jn, 0] if other[jn, 1] == c0 else other[jn, 1] if other[jn, 0] == c0 else -1)
                if cn >= 0 and cn != c0 and state[cn] >= 2:
                    cand = min(cand, strip_pull(v, cn, min(d, cand), xyz, ptr, other, ln, cs, c2, wg, peer, flat, nxt,
                                                prv, sid, off, ra, ex, state, rc, rs, rl))
            if cand < d * (1.0 - 1e-12):
                d = cand
                dist[v] = cand
                ra[v] = cand - off[v]
                rb[v] = ra[v]
                ex[v] = False
                wv[v] = -1
        if d > stop:
            break
        state[v] = 2
        if s == 1 and target[v]:
            tmargin = max(tmargin, hmax[v])
            remaining -= 1
            if n_targets > 0 and remaining == 0:
                # Where a vertex was ever queued again (exact features on flat fans), a neighbour
                # up to one edge farther may still offer a target a shorter path: go on that far.
                stop = min(stop, d + tmargin) if reopened else d
        on_line = d == 0.0
        rv = srow[v]
        sv = sid[v]
        fv = wv[v]
        for j in range(ptr[v], ptr[v + 1]):
            wj = wg[j]
            for k in range(2):
                u = np.int64(other[j, k])
                w = np.int64(other[j, 1 - k])
                su = state[u]
                if u == v or (su == 0 and code[u] == blocked):
                    continue
                fl = wj >= 0 and flat[wj]
                if su >= 2 and not (fl or on_line):
                    # A settled u takes only exact offers, and only a flat fan or a source vertex
                    # makes one: nothing below could change u (most offers on a curved mesh).
                    continue
                ju = peer[j, k]
                if su != 0 and dist[u] == 0.0 and not (fl and ju >= 0 and wg[ju] >= 0 and flat[wg[ju]]):
                    continue  # a source keeps its feature; at a flat fan others go to its slots
                l = ln[j, k]
                # The pseudo-source v: a shortest path may always bend at a vertex.
                best = d + l
                bsid = v
                boff = d
                bex = True
                bax = 0.0
                bay = 0.0
                bbx = 0.0
                bby = 0.0
                seg = False
                passed = v
                bline = line[v]
                if not (fl and ex[v]):
                    # The edge update keeps v's feature, a little farther (straight on past v).
                    bex = False
                    bsid = sv
                    boff = off[v]
                    bax = -ra[v]
                    bbx = -rb[v]
                    seg = sv >= n
                if ju >= 0 and w != v and w != u:
                    lw = ln[j, 1 - k]
                    wx = lw * cs[j, 0]
                    wy = lw * cs[j, 1] if k == 0 else -lw * cs[j, 1]
                    qx = wx - l
                    qy = wy
                    wset = state[w] >= 2
                    if lw > 0.0 and l > 0.0:
                        sw = sid[w]
                        if wset and on_line and dist[w] == 0.0 and orig[j, 1 - k]:
                            # Exact start: the polyline segment v-w is an edge of this face.
                            # It stays a segment even where its end is nearest, so that the
                            # vertices beyond, nearer its middle, still learn of it.
                            cx, cy, _ = nearest(True, 0.0, 0.0, wx, wy, l)
                            cand = np.sqrt((cx - l) ** 2 + cy * cy)
                            if cand <= best * (1.0 + 1e-12):
                                best = cand
                                passed = -1
                                a_ = min(v, w)
                                b_ = max(v, w)
                                bsid = n + a_ * n + b_
                                bline = True
                                bex = True
                                boff = 0.0
                                seg = True
                                if a_ == v:
                                    bax, bay, bbx, bby = 0.0, 0.0, wx, wy
                                else:
                                    bax, bay, bbx, bby = wx, wy, 0.0, 0.0
                        elif wset and sw == sv and off[w] == off[v]:
                            # Both corners carry the same feature: place it from their radii.
                            is_seg = sv >= n
                            seg_end = False
                            sv_end = sv
                            # v's fan angle tells on which side of vw the feature lies
                            hint = fv == wj and fv >= 0 and ex[v]
                            ha, hax, hay = polar(ra[v], pa[v], th[j, k], wrap[wj]) if hint else (False, 0.0, 0.0)
                            ok, ax, ay = locate(ra[v], ra[w], wx, wy, lw, l, 0.0, ha, hax, hay)
                            bx, by = ax, ay
                            if ok and is_seg:
                                hb, hbx, hby = polar(rb[v], pb[v], th[j, k], wrap[wj]) if hint else (False, 0.0, 0.0)
                                ok, bx, by = locate(rb[v], rb[w], wx, wy, lw, l, 0.0, hb, hbx, hby)
                            if ok and is_seg:
                                # Radii that drifted apart (curvature) can stretch the unfolded
                                # segment; a longer one would come too near: keep its nearer end.
                                ea = (sv - n) // n
                                eb = (sv - n) % n
                                true_len = edge_length(ptr, other, ln, ea, eb)
                                if (ax - bx) ** 2 + (ay - by) ** 2 > true_len * true_len * (1.0 + 1e-9):
                                    if (ax - l) ** 2 + ay * ay > (bx - l) ** 2 + by * by:
                                        ax, ay = bx, by
                                        sv_end = eb
                                    else:
                                        bx, by = ax, ay
                                        sv_end = ea
                                    is_seg = False
                                    seg_end = True
                            crossed = False
                            if ok:
                                cx, cy, which = nearest(is_seg, ax, ay, bx, by, l)
                                crossed = enters_face(k, l, qx, qy, cx, cy)
                            if crossed:
                                # (radii drifted on a curved surface can place the feature nearer
                                # than the straight line to it: no path, dropped)
                                r_u = np.sqrt((cx - l) ** 2 + cy * cy)
                                crossed = r_u >= straight_line(xyz, u, sv_end if seg_end else sv, n) * (1.0 - 1e-12)
                            if crossed:
                                cand = r_u + off[v]
                                jw = peer[j, 1 - k]
                                # exact where both radii are, and both corners' fans flat
                                cex = fl and ex[v] and ex[w] and jw >= 0 and wg[jw] >= 0 and flat[wg[jw]]
                                if better(cand, cex, sv, best, bex, bsid):
                                    best = cand
                                    # the corner nearer where the line crosses edge v-w: a strip
                                    # round it is tried before u is settled (strip_pull)
                                    den = wx * cy - wy * (cx - l)
                                    passed = v if den == 0.0 or abs(2.0 * l * cy) < abs(den) else w
                                    boff = off[v]
                                    bex = cex
                                    bsid = sv_end if seg_end else sv
                                    bline = line[v]
                                    seg = is_seg
                                    bax, bay, bbx, bby = ax, ay, bx, by
                                    if is_seg and which != 2 and not bex:
                                        # Off a flat patch a segment's two radii drift apart: its
                                        # nearest end, a point, is the sturdier feature.
                                        seg = False
                                        bsid = (sv - n) // n if which == 0 else (sv - n) % n
                                        bax, bay = cx, cy
                        elif wset and _SHARED and off[w] == off[v] and (sv >= n or sw >= n):
                            # The corners carry adjacent features of the polyline (a segment and
                            # its end, or two segments with an end in common): both know their
                            # radius to the shared end, which is placed from the two as a point.
                            pv = -1
                            pw = -1
                            if sv >= n and sw >= n:
                                va = (sv - n) // n
                                vb = (sv - n) % n
                                wa_ = (sw - n) // n
                                wb_ = (sw - n) % n
                                if va == wa_ or va == wb_:
                                    pv = va
                                elif vb == wa_ or vb == wb_:
                                    pv = vb
                                pw = pv
                            elif sv >= n:
                                if sw == (sv - n) // n or sw == (sv - n) % n:
                                    pv = sw
                                    pw = sw
                            elif (sw - n) // n == sv or (sw - n) % n == sv:
                                pv = sv
                                pw = sv
                            if pv >= 0:
                                rv_ = ra[v] if sv < n or pv == (sv - n) // n else rb[v]
                                rw_ = ra[w] if sw < n or pw == (sw - n) // n else rb[w]
                                ok, ax, ay = locate(rv_, rw_, wx, wy, lw, l, 0.0, False, 0.0, 0.0)
                                if ok:
                                    cx, cy, which = nearest(False, ax, ay, ax, ay, l)
                                    if enters_face(k, l, qx, qy, cx, cy):
                                        r_u = np.sqrt((cx - l) ** 2 + cy * cy)
                                        if r_u >= straight_line(xyz, u, pv, n) * (1.0 - 1e-12):
                                            cand = r_u + off[v]
                                            if better(cand, False, pv, best, bex, bsid):
                                                best = cand
                                                den = wx * cy - wy * (cx - l)
                                                passed = v if den == 0.0 or abs(2.0 * l * cy) < abs(den) else w
                                                boff = off[v]
                                                bex = False
                                                bsid = pv
                                                bline = line[v]
                                                seg = False
                                                bax, bay, bbx, bby = ax, ay, ax, ay
                        if fl and on_line:
                            # Every polyline segment v-x at v, placed by x's angle in v's flat fan:
                            # a segment whose own faces hold only sources (a boundary two vertices
                            # thick) still starts a front, from its ends' fans. Its edges of v's
                            # fan first, then the ones a flip took (engine/seeding.py).
                            lo_ = ptr[v]
                            nf = 2 * (ptr[v + 1] - lo_)
                            for r in range(nf + le_ptr[v + 1] - le_ptr[v]):
                                if r < nf:
                                    jj = lo_ + r // 2
                                    kk = r % 2
                                    x = np.int64(other[jj, kk])
                                    if wg[jj] != wj or not orig[jj, kk] or other[jj, 1 - kk] == u:
                                        continue  # another fan, no mesh edge, or this face's own
                                    lx = ln[jj, kk]
                                    tx = th[jj, kk]
                                else:
                                    q = le_ptr[v] + r - nf
                                    x = le_other[q]
                                    if le_fan[q] != wj:
                                        continue
                                    lx = le_len[q]
                                    tx = le_th[q]
                                if x == u or state[x] == 0 or dist[x] != 0.0:
                                    continue
                                ok, bx, by = polar(lx, tx, th[j, k], wrap[wj])
                                if not ok:
                                    continue
                                cx, cy, which = nearest(True, 0.0, 0.0, bx, by, l)
                                if not enters_face(k, l, qx, qy, cx, cy):
                                    continue
                                cand = np.sqrt((cx - l) ** 2 + cy * cy)
                                fid = n + min(v, x) * n + max(v, x)
                                if better(cand, True, fid, best, bex, bsid):
                                    best = cand
                                    passed = -1
                                    boff = 0.0
                                    bex = True
                                    bsid = fid
                                    bline = True
                                    seg = True
                                    if v < x:
                                        bax, bay, bbx, bby = 0.0, 0.0, bx, by
                                    else:
                                        bax, bay, bbx, bby = bx, by, 0.0, 0.0
                        if fl and ex[v] and fv == wj and d > 0.0:
                            # v's own feature, placed by its angle in v's flat fan: exact on a
                            # plane, and it needs no second corner, so fronts of different
                            # features meet without a gap and obtuse faces do no harm.
                            is_seg = sv >= n
                            ok, ax, ay = polar(ra[v], pa[v], th[j, k], wrap[wj])
                            bx, by = ax, ay
                            if ok and is_seg:
                                ok, bx, by = polar(rb[v], pb[v], th[j, k], wrap[wj])
                            if ok:
                                cx, cy, which = nearest(is_seg, ax, ay, bx, by, l)
                                if enters_face(k, l, qx, qy, cx, cy):
                                    cand = np.sqrt((cx - l) ** 2 + cy * cy) + off[v]
                                    if better(cand, True, sv, best, bex, bsid):
                                        best = cand
                                        passed = -1
                                        boff = off[v]
                                        bex = True
                                        bsid = sv
                                        bline = line[v]
                                        seg = is_seg
                                        bax, bay, bbx, bby = ax, ay, bx, by
                # The offers to u: the path found above, then v's other features (other sources'
                # fronts, engine/features.py), each placed by its angle in v's flat fan as above: where
                # fronts meet, the one a vertex did not keep still reaches the vertices beyond it that
                # need it. Written here, not called: a call per neighbour passing the front's 20
                # arrays (reference-counted each time) made the front 5-10x slower, and numba
                # cannot inline a call of more than 30 arguments (bench/README.md, "The edit path").
                for o in range(sec_f.shape[1] + 1):
                    if o >= 1:
                        q = o - 1
                        if not fl or rv < 0:
                            break  # slots are kept and offered at flat fans only
                        if not (sec_f[rv, q, 0] < _INF and sec_i[rv, q, 1] == wj and ju >= 0 and w != v
                                and w != u and l > 0.0):
                            continue
                        s2 = sec_i[rv, q, 0]
                        is_seg = s2 >= n
                        ok, ax, ay = polar(sec_f[rv, q, 2], sec_f[rv, q, 3], th[j, k], wrap[wj])
                        bx, by = ax, ay
                        if ok and is_seg:
                            ok, bx, by = polar(sec_f[rv, q, 4], sec_f[rv, q, 5], th[j, k], wrap[wj])
                        if not ok:
                            continue
                        cx, cy, which = nearest(is_seg, ax, ay, bx, by, l)
                        r_u = np.sqrt((cx - l) ** 2 + cy * cy)
                        if not enters_face(k, l, qx, qy, cx, cy) or r_u < straight_line(xyz, u, s2, n) * (1.0 - 1e-12):
                            continue  # (nearer than the straight line: no such path, as above)
                        best = r_u + sec_f[rv, q, 1]
                        bsid = s2
                        boff = sec_f[rv, q, 1]
                        bex = True
                        bline = sec_i[rv, q, 2] != 0
                        passed = -1
                        seg = is_seg
                        bax, bay, bbx, bby = ax, ay, bx, by
                    # The offer of a path of length best to feature bsid, laid in the frame of face
                    # (v, u, w) (v at the origin, u = (l, 0); A = (bax, bay), B = (bbx, bby)): the
                    # shortest becomes u's feature (queued); an exact one from another feature that
                    # loses, or the feature it replaces, goes to u's slots where u's fan is
                    # flat (there its angle places it again with no second corner).
                    su = state[u]
                    primary = True
                    if dist[u] == 0.0:
                        primary = False
                    elif su >= 2:
                        # A settled vertex offered a shorter path is queued again, but only for an exact
                        # feature (placed through flat fans): on a curved surface two vertices could
                        # otherwise keep shortening each other's approximate unfolding.
                        if not bex or not best < dist[u] * (1.0 - 1e-12):
                            primary = False
                        else:
                            state[u] = 3
                            reopened = True
                    elif best < dist[u] * (1.0 - 1e-12):
                        if su == 0:
                            clear(sec_f, srow[u])
                        touched, n_touched = touch(touched, n_touched, state, u)
                    elif not (best <= dist[u] * (1.0 + 1e-12) and (bex > ex[u] or (bex == ex[u] and bsid > sid[u]))):
                        # On a tie (to rounding) a fixed preference, not the order of arrival, picks the
                        # feature (as in better). So a mesh scaled by 1e6 gives the same.
                        primary = False
                    fan_ok = ju >= 0 and wg[ju] >= 0 and flat[wg[ju]]
                    if not primary:
                        if bex and fan_ok and bsid != sid[u] and bsid != u and best > 0.0 and real(bsid, n, seeds):
                            r2a = np.sqrt((bax - l) ** 2 + bay * bay)
                            r2b = np.sqrt((bbx - l) ** 2 + bby * bby) if seg else r2a
                            p2a, p2b = fan_angles(bax, bay, bbx, bby, seg, l, th[ju, 1 - k])
                            kept = keep(sec_f, sec_i, srow[u], best, boff, r2a, p2a, r2b, p2b, bsid, wg[ju], bline,
                                        sid[u], n)
                        else:
                            kept = False
                        if kept:
                            if su >= 2 and _REQUEUE_SECOND:
                                # settled: its other features must still reach the neighbours beyond it
                                state[u] = 3
                                reopened = True
                                heapq.heappush(heap, (dist[u], u))
                        continue  # u keeps its feature
                    drop(sec_f, sec_i, srow[u], bsid)
                    if (bsid != sid[u] and sid[u] != u and real(sid[u], n, seeds) and dist[u] < _INF and ex[u]
                            and wv[u] >= 0 and flat[wv[u]]):
                        # the feature replaced stays among the others
                        keep(sec_f, sec_i, srow[u], dist[u], off[u], ra[u], pa[u], rb[u], pb[u], sid[u], wv[u], line[u],
                             bsid, n)
                    dist[u] = best
                    near[u] = -1 if bex or bline else passed
                    line[u] = bline
                    off[u] = boff
                    ex[u] = bex
                    sid[u] = bsid
                    ra[u] = np.sqrt((bax - l) ** 2 + bay * bay)
                    if seg:
                        rb[u] = np.sqrt((bbx - l) ** 2 + bby * bby)
                    else:
                        rb[u] = ra[u]
                        bbx = bax
                        bby = bay
                    # The fan angles are read only at flat fans (one-corner placement) and for exact
                    # features (the side hint): spare the arctangents elsewhere.
                    if ju >= 0 and wg[ju] >= 0 and (bex or flat[wg[ju]]):
                        wv[u] = wg[ju]
                        pa[u], pb[u] = fan_angles(bax, bay, bbx, bby, seg, l, th[ju, 1 - k])
                    else:
                        wv[u] = -1
                    heapq.heappush(heap, (best, u))
    # Trial vertices never settled are beyond the stop: they are not part of the answer.
    return settled(touched, n_touched, state, dist, limit), n
