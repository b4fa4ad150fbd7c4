"""Compiled kernels of the spatial tree (numba, optional): descent, splice, merge, compact, overlap.

Each kernel is plain Python over numpy arrays; with numba installed they are compiled here
(`KERNELS`), without it `SpatialTree` uses its numpy path. numba resolves a kernel's callees from
this module's globals when the kernel is first compiled, so the helpers are rebound to their
compiled versions at import, before any call. The cell classifier comes from finger_geometry
(`classify_masked`), the same solid that `finger_geometry.classify_cells` tests.
"""

from __future__ import annotations

import numpy as np

from grasp_nodes.core.space_sweeper import finger_geometry as fg
from grasp_nodes.core.space_sweeper.cell_states import EMPTY, UNEXPLORED

_classify_masked = fg.classify_masked  # compiled when numba is installed (finger_geometry)
_ALL_LINKS = fg.ALL_LINKS


def _grow(a: np.ndarray, n: int) -> np.ndarray:  # pragma: no cover - compiled
    if n < a.shape[0]:
        return a
    out = np.empty((2 * a.shape[0] + 16,) + a.shape[1:], a.dtype)  # noqa: RUF005 (numba)
    out[: a.shape[0]] = a
    return out


def _fit(a: np.ndarray, n: int) -> np.ndarray:  # pragma: no cover - compiled
    """`a`, or a copy with room for at least n + 1 rows (and at least twice as many)."""
    if n < a.shape[0]:
        return a
    out = np.empty((max(2 * a.shape[0] + 16, n + 1),) + a.shape[1:], a.dtype)  # noqa: RUF005
    out[: a.shape[0]] = a
    return out


def _descend_kernel(f_ijk, f_lev, f_st, lo, hi, depth, vmin, size, kinds, table, slack,
                    offsets, premerge):  # pragma: no cover - compiled
    """The level-by-level loop of `SpatialTree.sweep` for one solid, in the same order.

    Returns (ok, emptied, first-pass states/split/boundary flags, new rows (ijk, level, state,
    count), boundary cells among new rows (ijk, count)); ok = False when some cell was unsure.
    Each cell carries the mask of links its parent could not rule out (`classify_masked`):
    near the finger's surface most cells are near one link only, so the others are not
    tested again at every finer level. The output arrays are grown once per level, for the
    most rows the level can emit, not checked per row.

    `premerge` (no contact; the finish merges refinement back): an UNEXPLORED cell that
    touches the solid is not split when no descendant can end up inside it. A descendant
    (half edge g, centre within its parent's circumradius minus its own of the parent's
    centre) lies inside a convex link only if the link holds its inscribed ball, i.e. its
    centre is >= g deep; signed distances being 1-Lipschitz, none can be if the link's
    distance at this cell's centre exceeds reach - (1 + sqrt(dims)) * min half edge + 4 slacks
    (the smallest descendants are the deepest-reaching). Its descendants would all stay
    UNEXPLORED and merge back into it, so the table ends the same; none of them is
    classified (most of the refinement outside the finger's surface).
    """
    n0, dims = f_ijk.shape
    nd = 1 << dims
    st0 = f_st.copy()
    split0 = np.zeros(n0, np.bool_)
    bnd0 = np.zeros(n0, np.bool_)
    n_ijk = np.empty((max(16, 4 * n0), dims), np.int64)
    n_lev = np.empty(n_ijk.shape[0], np.uint8)
    n_st = np.empty(n_ijk.shape[0], np.uint8)
    b_ijk = np.empty((64, dims), np.int64)
    n_new = 0
    n_bnd = 0
    emptied = 0
    cur_ijk, cur_lev, cur_st = f_ijk, f_lev, f_st
    cur_mask = np.full(n0, _ALL_LINKS, np.int64)
    deep_off = (1.0 + np.sqrt(float(dims))) * 0.5 * size - 4.0 * slack
    first = True
    while cur_ijk.shape[0] > 0:
        n_cur = cur_ijk.shape[0]  # emits at most nd rows per cell, one boundary cell per cell
        n_ijk = _fit(n_ijk, n_new + nd * n_cur)
        n_lev = _fit(n_lev, n_new + nd * n_cur)
        n_st = _fit(n_st, n_new + nd * n_cur)
        b_ijk = _fit(b_ijk, n_bnd + n_cur)
        n_split = 0
        split = np.zeros(cur_ijk.shape[0], np.bool_)
        c_mask = np.empty(cur_ijk.shape[0], np.int64)  # links the children must test
        for i in range(cur_ijk.shape[0]):
            span = 1 << (depth - int(cur_lev[i]))
            fspan = float(span)
            half = 0.5 * fspan * size
            x0 = vmin[0] + (float(cur_ijk[i, 0]) + 0.5 * fspan) * size
            x1 = vmin[1] + (float(cur_ijk[i, 1]) + 0.5 * fspan) * size
            x2 = vmin[2] + (float(cur_ijk[i, 2]) + 0.5 * fspan) * size if dims == 3 else 0.0
            reach = half * np.sqrt(float(dims))
            ins, tch, uns, c_mask[i], deep = _classify_masked(
                kinds, table, dims, x0, x1, x2, half, slack, cur_mask[i], reach - deep_off)
            if uns:
                return (False, 0, st0, split0, bnd0, n_ijk, n_lev, n_st, 0, b_ijk, 0)
            st = cur_st[i]
            if ins:
                st = EMPTY
                emptied += span ** dims
            at_min = int(cur_lev[i]) == depth
            sp = tch and not ins and not at_min and (
                deep or not premerge or cur_st[i] != UNEXPLORED)
            bnd = tch and not ins and at_min
            split[i] = sp
            n_split += sp
            if first:
                st0[i] = st
                split0[i] = sp
                bnd0[i] = bnd
            else:
                if not sp:
                    for a in range(dims):
                        n_ijk[n_new, a] = cur_ijk[i, a]
                    n_lev[n_new] = cur_lev[i]
                    n_st[n_new] = st
                    n_new += 1
                if bnd:
                    for a in range(dims):
                        b_ijk[n_bnd, a] = cur_ijk[i, a]
                    n_bnd += 1
        nxt_ijk = np.empty((n_split * nd, dims), np.int64)
        nxt_lev = np.empty(n_split * nd, np.uint8)
        nxt_st = np.empty(n_split * nd, np.uint8)
        nxt_mask = np.empty(n_split * nd, np.int64)
        n_nxt = 0
        for i in range(cur_ijk.shape[0]):
            if not split[i]:
                continue
            cs = 1 << (depth - int(cur_lev[i]) - 1)
            st = st0[i] if first else cur_st[i]
            for k in range(nd):
                visit = True
                for a in range(dims):
                    c = cur_ijk[i, a] + offsets[k, a] * cs
                    if c > hi[a] or c + cs - 1 < lo[a]:
                        visit = False
                if visit:
                    for a in range(dims):
                        nxt_ijk[n_nxt, a] = cur_ijk[i, a] + offsets[k, a] * cs
                    nxt_lev[n_nxt] = cur_lev[i] + 1
                    nxt_st[n_nxt] = st
                    nxt_mask[n_nxt] = c_mask[i]
                    n_nxt += 1
                else:
                    for a in range(dims):
                        n_ijk[n_new, a] = cur_ijk[i, a] + offsets[k, a] * cs
                    n_lev[n_new] = cur_lev[i] + 1
                    n_st[n_new] = st
                    n_new += 1
        cur_ijk, cur_lev, cur_st = nxt_ijk[:n_nxt], nxt_lev[:n_nxt], nxt_st[:n_nxt]
        cur_mask = nxt_mask[:n_nxt]
        first = False
    return (True, emptied, st0, split0, bnd0, n_ijk, n_lev, n_st, n_new, b_ijk, n_bnd)


def _spread_one(x, dims):  # pragma: no cover - compiled
    """_part1by1 / _part1by2 of one value."""
    x = np.uint64(x)
    if dims == 2:
        x &= np.uint64(0xFFFFFFFF)
        x = (x | (x << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
        x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
        x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
        x = (x | (x << np.uint64(2))) & np.uint64(0x3333333333333333)
        return (x | (x << np.uint64(1))) & np.uint64(0x5555555555555555)
    x &= np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    return (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)


def _morton_one(ijk, row, dims):  # pragma: no cover - compiled
    """Morton code of one cell (row of an [n, dims] integer array); same bits as morton_encode."""
    code = np.uint64(0)
    for a in range(dims):
        code |= _spread_one(ijk[row, a], dims) << np.uint64(a)
    return code


def _argsort_runs(keys):  # pragma: no cover - compiled
    """Stable argsort of keys made of a few ascending runs (the descent emits new rows level by
    level, each batch already in Morton order): natural merge sort, O(n log runs). Keys move
    with their indices (contiguous reads in every pass, no indirect key lookups)."""
    n = keys.shape[0]
    i_a = np.arange(n)
    if n < 2:
        return i_a
    k_a = keys.copy()
    k_b = np.empty(n, keys.dtype)
    i_b = np.empty(n, np.int64)
    bounds = np.empty(n + 1, np.int64)  # run starts, then n
    nb = 1
    bounds[0] = 0
    for i in range(1, n):
        if keys[i] < keys[i - 1]:
            bounds[nb] = i
            nb += 1
    bounds[nb] = n
    nb += 1
    while nb > 2:
        w = 1
        for r in range(0, nb - 1, 2):
            a0, a1 = bounds[r], bounds[r + 1]
            if r + 2 >= nb:  # odd run out: carry over
                k_b[a0:a1] = k_a[a0:a1]
                i_b[a0:a1] = i_a[a0:a1]
                bounds[w] = a1
                w += 1
                continue
            b1 = bounds[r + 2]
            i, j, o = a0, a1, a0
            while i < a1 and j < b1:
                if k_a[j] < k_a[i]:
                    k_b[o], i_b[o] = k_a[j], i_a[j]
                    j += 1
                else:
                    k_b[o], i_b[o] = k_a[i], i_a[i]
                    i += 1
                o += 1
            while i < a1:
                k_b[o], i_b[o] = k_a[i], i_a[i]
                i += 1
                o += 1
            while j < b1:
                k_b[o], i_b[o] = k_a[j], i_a[j]
                j += 1
                o += 1
            bounds[w] = b1
            w += 1
        nb = w
        k_a, k_b = k_b, k_a
        i_a, i_b = i_b, i_a
    return i_a


def _bisect(a, lo, hi, v):  # pragma: no cover - compiled
    """First index in [lo, hi) of sorted `a` with a[index] >= v (hi if none)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _move_rows(codes, levels, states, ijk, dst, i0, i1):  # pragma: no cover - compiled
    """Rows [i0, i1) to row dst, in place (the ranges may overlap; no temporary copy). One
    loop per column array rather than one row at a time: these moves shift most of the table
    on every update, and a plain loop over one array compiles to a block move."""
    if dst < i0:
        for i in range(i0, i1):
            codes[dst + i - i0] = codes[i]
        for i in range(i0, i1):
            levels[dst + i - i0] = levels[i]
        for i in range(i0, i1):
            states[dst + i - i0] = states[i]
        for i in range(i0, i1):
            for a in range(ijk.shape[1]):
                ijk[dst + i - i0, a] = ijk[i, a]
    elif dst > i0:
        for i in range(i1 - 1, i0 - 1, -1):
            codes[dst + i - i0] = codes[i]
        for i in range(i1 - 1, i0 - 1, -1):
            levels[dst + i - i0] = levels[i]
        for i in range(i1 - 1, i0 - 1, -1):
            states[dst + i - i0] = states[i]
        for i in range(i1 - 1, i0 - 1, -1):
            for a in range(ijk.shape[1]):
                ijk[dst + i - i0, a] = ijk[i, a]


def _finish_kernel(codes, levels, states, ijk, base, n, src, split0, bnd0, n_ijk, n_lev, n_st,
                   n_new, b_ijk, n_bnd, depth, premerge):  # pragma: no cover - compiled
    """The sweep's bookkeeping after a compiled descent, in place: rows [base, base + n) of the
    buffers are the table, and there is room for the result after it. Each split row is
    replaced by its new descendant leaves, which fill exactly its Morton range. The longest run
    of rows between two split rows (or before the first, or after the last) stays where it
    is: a backward pass moves the rows after it up by the growth so far, a forward pass the
    rows before it down into the free rows before the table (as far as there are enough of
    them), each writing the sorted descendants in the gaps. The changes of one update lie
    in the finger's part of the Morton order, so this moves about half as many rows as always
    moving the tail.

    `premerge`: first merge full sibling groups among each split row's descendants (at most
    back up to the split row itself), as `SpatialTree.merge` would right after this sweep —
    most of the refinement of an update without contact merges back, so this saves writing
    and re-reading it; the merge over the touched rows then does the rest (same result: merging
    converges to one fixpoint). Only for updates without contact: merged away boundary cells
    are then not needed.

    Returns (new base, rows in the table, touched rows: kept rows of `src` and every new row
    ascending, boundary cells: first the old rows flagged in `bnd0` in `src` order, then `b_ijk`
    in emission order; both relative to the new base)."""
    dims = ijk.shape[1]
    nd = 1 << dims
    nc = np.empty(n_new, np.uint64)
    for j in range(n_new):
        nc[j] = _morton_one(n_ijk, j, dims)
    order = _argsort_runs(nc)
    m = 0
    for s_i in range(src.shape[0]):
        m += split0[s_i]
    rows = np.empty(m, np.int64)  # split rows, ascending
    cnt = np.empty(m, np.int64)  # new rows replacing each
    o_code = np.empty(n_new, np.uint64)  # the new rows, sorted (and pre-merged)
    o_lev = np.empty(n_new, np.uint8)
    o_st = np.empty(n_new, np.uint8)
    o_row = np.empty(n_new, np.int64)  # row of n_ijk holding the min corner
    n_out = 0
    k = 0
    j = 0
    for s_i in range(src.shape[0]):
        if not split0[s_i]:
            continue
        r = src[s_i]
        end = codes[base + r] + (np.uint64(1) << np.uint64(dims * (depth - int(levels[base + r]))))
        start = n_out
        while j < n_new and nc[order[j]] < end:
            jj = order[j]
            o_code[n_out], o_lev[n_out], o_st[n_out], o_row[n_out] = (
                nc[jj], n_lev[jj], n_st[jj], jj)
            n_out += 1
            j += 1
            while premerge and n_out - start >= nd:  # the stack top a full sibling group?
                g = n_out - nd
                lev = int(o_lev[g])
                if lev <= int(levels[base + r]) or o_st[g] > EMPTY:
                    break
                step = np.uint64(1) << np.uint64(dims * (depth - lev))
                if o_code[g] % (step << np.uint64(dims)) != 0:
                    break
                ok = True
                for q in range(1, nd):
                    if (o_lev[g + q] != lev or o_st[g + q] != o_st[g]
                            or o_code[g + q] != o_code[g] + np.uint64(q) * step):
                        ok = False
                        break
                if not ok:
                    break
                o_lev[g] = lev - 1
                n_out = g + 1
        rows[k], cnt[k] = r, n_out - start
        k += 1
    total = n + n_out - m
    # the run of rows that stays: before split row piv (0: the head, m: the tail); the
    # growth of the split rows before it goes to the free rows before the table
    piv, best, down = 0, rows[0] if m else n, 0
    grow = 0
    for k in range(m):
        grow += cnt[k] - 1
        gap = (rows[k + 1] if k + 1 < m else n) - rows[k] - 1
        if grow > base:
            break
        if gap > best:
            piv, best, down = k + 1, gap, grow
    shift = total - n - down  # backward pass: split rows piv .. m-1, rows after them move up
    hi_old = n
    jn = n_out
    for k in range(m - 1, piv - 1, -1):
        r = rows[k]
        _move_rows(codes, levels, states, ijk, base + r + 1 + shift, base + r + 1, base + hi_old)
        shift -= cnt[k] - 1
        at = base + r + shift
        for q in range(cnt[k]):
            jj = jn - cnt[k] + q
            codes[at + q], levels[at + q], states[at + q] = o_code[jj], o_lev[jj], o_st[jj]
            for a in range(dims):
                ijk[at + q, a] = n_ijk[o_row[jj], a]
        jn -= cnt[k]
        hi_old = r
    shift = -down  # forward pass: split rows 0 .. piv-1, rows before them move down
    lo_old = 0
    jn = 0
    for k in range(piv):
        r = rows[k]
        _move_rows(codes, levels, states, ijk, base + lo_old + shift, base + lo_old, base + r)
        at = base + r + shift
        for q in range(cnt[k]):
            jj = jn + q
            codes[at + q], levels[at + q], states[at + q] = o_code[jj], o_lev[jj], o_st[jj]
            for a in range(dims):
                ijk[at + q, a] = n_ijk[o_row[jj], a]
        jn += cnt[k]
        shift += cnt[k] - 1
        lo_old = r + 1
    base -= down
    t_codes, t_levels = codes[base:base + total], levels[base:base + total]
    n_new = n_out
    touched = np.empty(src.shape[0] - m + n_new, np.int64)
    bnd = np.empty(n_bnd + src.shape[0], np.int64)
    n_t = 0
    n_b = 0
    k = 0
    grown = 0  # rows added before the current old row
    for s_i in range(src.shape[0]):
        r = src[s_i]
        while k < m and rows[k] < r:
            grown += cnt[k] - 1
            k += 1
        if split0[s_i]:
            for q in range(cnt[k]):
                touched[n_t] = r + grown + q
                n_t += 1
        else:
            touched[n_t] = r + grown
            n_t += 1
            if bnd0[s_i]:
                bnd[n_b] = r + grown
                n_b += 1
    for q in range(n_bnd):
        c = _morton_one(b_ijk, q, dims)
        p = _bisect(t_codes, 0, total, c)
        if p < total and t_codes[p] == c and t_levels[p] == depth:
            bnd[n_b] = p
            n_b += 1
    return base, total, touched, bnd[:n_b]


def _splice_kernel(codes, levels, states, ijk, keep, was_touched, n_codes, n_lev, n_st, n_ijk
                   ):  # pragma: no cover - compiled
    """`SpatialTree._splice` as one linear merge of the kept rows with the new sorted rows."""
    n_keep = 0
    for i in range(codes.shape[0]):
        n_keep += keep[i]
    total = n_keep + n_codes.shape[0]
    o_codes = np.empty(total, codes.dtype)
    o_lev = np.empty(total, levels.dtype)
    o_st = np.empty(total, states.dtype)
    o_ijk = np.empty((total, ijk.shape[1]), ijk.dtype)
    touched = np.empty(total, np.int64)
    n_t = 0
    i = 0
    j = 0
    for o in range(total):
        while i < codes.shape[0] and not keep[i]:
            i += 1
        if j < n_codes.shape[0] and (i >= codes.shape[0] or n_codes[j] < codes[i]):
            o_codes[o], o_lev[o], o_st[o] = n_codes[j], n_lev[j], n_st[j]
            for a in range(ijk.shape[1]):
                o_ijk[o, a] = n_ijk[j, a]
            touched[n_t] = o
            n_t += 1
            j += 1
        else:
            o_codes[o], o_lev[o], o_st[o] = codes[i], levels[i], states[i]
            for a in range(ijk.shape[1]):
                o_ijk[o, a] = ijk[i, a]
            if was_touched[i]:
                touched[n_t] = o
                n_t += 1
            i += 1
    return o_codes, o_lev, o_st, o_ijk, touched[:n_t]


def _gallop(a, lo, v):  # pragma: no cover - compiled
    """np.searchsorted(a, v) (first index with a[index] >= v) when it is known to be >= lo:
    doubling steps from lo, then bisection — a few probes near lo instead of a search of the
    whole table (the merge looks up ascending codes)."""
    n = a.shape[0]
    if lo >= n or a[lo] >= v:
        return lo
    step = 1
    while lo + step < n and a[lo + step] < v:
        step *= 2
    return _bisect(a, lo + step // 2 + 1, min(lo + step, n), v)


def _sorted_unique(x):  # pragma: no cover - compiled
    """np.unique(x); linear when x is already non-decreasing (the merge's candidates come in
    table order, so their parents do too, except the merged parents of the level below)."""
    for i in range(1, x.shape[0]):
        if x[i] < x[i - 1]:
            return np.unique(x)
    out = np.empty(x.shape[0], x.dtype)
    m = 0
    for i in range(x.shape[0]):
        if m == 0 or x[i] != out[m - 1]:
            out[m] = x[i]
            m += 1
    return out[:m]


def _merge_kernel(codes, levels, states, cand_codes, cand_lev, depth, dims
                  ):  # pragma: no cover - compiled
    """`SpatialTree.merge` level by level, one parent group at a time (groups of one level are
    disjoint, so this equals the numpy version's all-at-once check). Edits `levels` in place
    (255 = dropped) and returns the dropped rows, ascending."""
    nd = 1 << dims
    n = codes.shape[0]
    dead = np.empty(64, np.int64)
    n_dead = 0
    cc = cand_codes.copy()
    cl = cand_lev.copy()
    m = cc.shape[0]
    pos = np.empty(nd, np.int64)
    for level in range(depth, 0, -1):
        shift = np.uint64(dims * (depth - level + 1))
        step = np.uint64(1) << np.uint64(dims * (depth - level))
        parents = np.empty(m, np.uint64)
        n_par = 0
        for i in range(m):
            if cl[i] == level:
                parents[n_par] = cc[i] >> shift
                n_par += 1
        if n_par == 0:
            continue
        parents = _sorted_unique(parents[:n_par])
        merged = np.empty(parents.shape[0], np.uint64)
        n_m = 0
        last0 = 0  # parents ascend, so do their first children's rows
        for g in range(parents.shape[0]):
            first = parents[g] << shift
            ok = True
            for k in range(nd):
                child = first + np.uint64(k) * step
                p = pos[k - 1] + 1 if k else 0  # siblings usually follow each other
                if k == 0 or p >= n or codes[p] != child:
                    p = min(_gallop(codes, last0 if k == 0 else p, child), n - 1)
                    if k == 0:
                        last0 = p
                if codes[p] != child or levels[p] != level:
                    ok = False
                    break
                pos[k] = p
            if not ok:
                continue
            st = states[pos[0]]
            if st > EMPTY:
                continue
            for k in range(1, nd):
                if states[pos[k]] != st:
                    ok = False
                    break
            if not ok:
                continue
            levels[pos[0]] = level - 1
            for k in range(1, nd):
                dead = _grow(dead, n_dead)
                dead[n_dead] = pos[k]
                n_dead += 1
                levels[pos[k]] = 255
            merged[n_m] = first
            n_m += 1
        # candidates of this level are done; merged parents join the next level's
        keep_n = 0
        for i in range(m):
            if cl[i] != level:
                cc[keep_n] = cc[i]
                cl[keep_n] = cl[i]
                keep_n += 1
        if keep_n + n_m > cc.shape[0]:
            cc2 = np.empty(keep_n + n_m, np.uint64)
            cl2 = np.empty(keep_n + n_m, np.int64)
            cc2[:keep_n] = cc[:keep_n]
            cl2[:keep_n] = cl[:keep_n]
            cc, cl = cc2, cl2
        for g in range(n_m):
            cc[keep_n + g] = merged[g]
            cl[keep_n + g] = level - 1
        m = keep_n + n_m
    return np.sort(dead[:n_dead])


def _compact_kernel(codes, levels, states, ijk, base, n, dead):  # pragma: no cover - compiled
    """Drop the rows `dead` (ascending, relative to the table at rows [base, base + n) of the
    buffers) in place, the merge's final compaction; returns (new base, new row count). The
    longest run of rows between two dead ones (or before the first, or after the last) stays
    where it is: the rows after it move down, the rows before it move up."""
    n_dead = dead.shape[0]
    if n_dead == 0:
        return base, n
    q, best = 0, dead[0]  # the run that stays ends at dead row q (q = n_dead: the tail)
    for k in range(n_dead):
        gap = (dead[k + 1] if k + 1 < n_dead else n) - dead[k] - 1
        if gap > best:
            q, best = k + 1, gap
    for k in range(q, n_dead):  # rows after dead row k move down by k - q + 1
        end = dead[k + 1] if k + 1 < n_dead else n
        _move_rows(codes, levels, states, ijk, base + dead[k] - (k - q), base + dead[k] + 1,
                   base + end)
    for k in range(q - 1, -1, -1):  # rows before dead row k move up by q - k
        start = dead[k - 1] + 1 if k > 0 else 0
        _move_rows(codes, levels, states, ijk, base + start + (q - k), base + start,
                   base + dead[k])
    return base + q, n - n_dead


def _overlap_kernel(ijk, levels, first, last, lo, hi, depth):  # pragma: no cover - compiled
    """Rows in the disjoint sorted ranges [first, last) overlapping the cell box [lo, hi]."""
    n = 0
    for r in range(first.shape[0]):
        n += max(last[r] - first[r], 0)
    out = np.empty(n, np.int64)
    m = 0
    dims = ijk.shape[1]
    for r in range(first.shape[0]):
        for i in range(first[r], last[r]):
            span = 1 << (depth - int(levels[i]))
            hit = True
            for a in range(dims):
                c = int(ijk[i, a])
                if c > hi[a] or c + span - 1 < lo[a]:
                    hit = False
                    break
            if hit:
                out[m] = i
                m += 1
    return out[:m]


def _upper_bound(a, v):  # pragma: no cover - compiled
    """np.searchsorted(a, v, "right") for one value."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _overlap_rows_kernel(codes, ijk, levels, lo, hi, depth, range_levels
                         ):  # pragma: no cover - compiled
    """`SpatialTree.overlapping_indices` in one call (same pieces, same rows)."""
    dims = ijk.shape[1]
    extent = 1
    for a in range(dims):
        extent = max(extent, hi[a] - lo[a] + 1)
    bits = 0
    while (1 << (bits + 1)) <= extent:
        bits += 1  # = extent.bit_length() - 1
    shift = max(0, bits - range_levels)
    n_lo = lo >> shift
    n_hi = hi >> shift
    count = 1
    for a in range(dims):
        count *= n_hi[a] - n_lo[a] + 1
    first = np.empty(count, np.int64)
    last = np.empty(count, np.int64)
    corner = np.empty((2, dims), np.int64)
    node = n_lo.copy()
    for q in range(count):  # pieces in meshgrid "ij" order (last axis fastest)
        for a in range(dims):
            corner[0, a] = max(node[a] << shift, lo[a])
            corner[1, a] = min(((node[a] + 1) << shift) - 1, hi[a])
        first[q] = _upper_bound(codes, _morton_one(corner, 0, dims)) - 1
        last[q] = _upper_bound(codes, _morton_one(corner, 1, dims))
        a = dims - 1
        while a >= 0:
            node[a] += 1
            if node[a] <= n_hi[a]:
                break
            node[a] = n_lo[a]
            a -= 1
    order = np.argsort(first, kind="mergesort")
    f2 = np.empty(count, np.int64)
    l2 = np.empty(count, np.int64)
    run = -(1 << 62)
    for q in range(count):
        prev = run
        run = max(run, last[order[q]])
        l2[q] = run
        f2[q] = max(first[order[q]], prev if q else 0)
    return _overlap_kernel(ijk, levels, f2, l2, lo, hi, depth)


KERNELS: dict | None = None
if fg.HAVE_NUMBA:
    import numba

    _inline = numba.njit(cache=True, inline="always")
    _jit = numba.njit(cache=True)
    _grow = _inline(_grow)
    _fit = _inline(_fit)
    _spread_one = _inline(_spread_one)
    _morton_one = _inline(_morton_one)
    _move_rows = _inline(_move_rows)
    _bisect = _inline(_bisect)
    _gallop = _inline(_gallop)
    _sorted_unique = _jit(_sorted_unique)
    _upper_bound = _inline(_upper_bound)
    _argsort_runs = _jit(_argsort_runs)
    _overlap_kernel = _jit(_overlap_kernel)
    _splice_kernel = _jit(_splice_kernel)
    KERNELS = {"finish": _jit(_finish_kernel), "descend": _jit(_descend_kernel),
               "splice": _splice_kernel, "merge": _jit(_merge_kernel),
               "compact": _jit(_compact_kernel), "overlap_rows": _jit(_overlap_rows_kernel),
               "slack_eps": fg.SLACK_EPS}


def kernels_on() -> bool:
    """Compiled kernels available and not switched off (finger_geometry.USE_NUMBA)."""
    return KERNELS is not None and fg.USE_NUMBA
