"""The batch path's compiled chain stages (numba; for :mod:`._numba_batch`'s one pass).

:func:`gimbalpin.motion._numba_batch.batch_pass` walks one rig's chain
(:class:`~gimbalpin.motion.batch_kernel.ChainArrays`) with these stages. It is vectorised
*across the states*: the block is cut into chunks of
:data:`CH` states, and every stage (the body, each joint, each frame) is one loop over a chunk,
on buffers of 18 rows of :data:`CH` numbers each (a structure of arrays that stays in L1/L2).
The rows are read and written at constant offsets of one flat buffer, so that the compiler can
prove the loads and stores of a loop apart with one check and vectorises it (with a 2-D array
or one array per row it does not: too many pointers to check, and the loop runs scalar, 3-4x
slower). A joint's sine and cosine come from :func:`_sincos`, a polynomial the compiler
vectorises too (libm's ``cos`` and ``sin`` cost 8 ns each here, a quarter of the pass).

Buffer rows (a step's, the body's, a frame's): 0-8 the rotation R_wf row-major (R[i, j] at row
3i + j), 9-11 the origin p [m] (for a step also its joint's origin: a turn does not move it);
then for a step 12-14 its joint's world axis (15-17 unused), for the body 12-14 omega_B and
15-17 v_B (world axes), for a frame 12-14 omega_F [rad/s] and 15-17 v_F [m/s].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._numba_store import put, put_nt

__all__ = ["CH", "chunk_out"]

#: States per chunk: 264 states x 18 rows of float64 (37 KiB per buffer) stay in cache. Not a
#: power of two: rows 2112 bytes (33 cache lines) apart do not share their addresses' low 12
#: bits every other row, as rows 2048 bytes apart do (a load then waits on an unrelated store,
#: "4K aliasing"): 3-4 % faster a state than 256 (measured at 10^5 states, every mode).
CH = 264
_ROWS = 18
_OPT = {"nogil": True, "fastmath": {"contract"}}
#: |x| beyond which :func:`_sincos` calls libm (its reduction by pi/2 is exact below 2^20).
_SINCOS_MAX = 1.0e5
#: The largest finite float: ``not abs(x) <= _FMAX`` where x is NaN or infinite.
_FMAX = 1.7976931348623157e308


@njit(**_OPT)
def _sincos(x, m, c_out, s_out):  # noqa: D417
    """c_out[k], s_out[k] = cos x[k], sin x[k] for k < m (within an ulp or so).

    Cody and Waite's reduction by pi/2 in three parts (exact for |x| < 2^20 pi/2) and fdlibm's
    polynomials on [-pi/4, pi/4]; beyond :data:`_SINCOS_MAX` (and for NaN, inf) libm's.
    """
    for k in range(m):
        a = x[k]
        n = np.rint(a * 0.63661977236758134308)
        r = ((a - n * 1.57079632673412561417e+00) - n * 6.07710050630396597660e-11) \
            - n * 2.02226624871116645580e-21
        z = r * r
        sp = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
            -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
                -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
        cp = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (
            -1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (
                -2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
                                                   + z * -1.13596475577881948265e-11)))))
        h = n * 0.5
        odd = h != np.floor(h)  # quadrant n mod 4: odd, and >= 2
        q = n * 0.25
        hi = (q - np.floor(q)) >= 0.5
        s1 = cp if odd else sp
        c1 = sp if odd else cp
        c1 = -c1 if odd else c1
        c_out[k] = -c1 if hi else c1
        s_out[k] = -s1 if hi else s1
    for k in range(m):
        if not abs(x[k]) <= _SINCOS_MAX:
            c_out[k], s_out[k] = np.cos(x[k]), np.sin(x[k])


@njit(**_OPT)
def _place(src, dst, m, M, t):  # noqa: D417
    """Rows 0-11 of dst: the pose of src's rows 0-11 times the fixed placement (M, t)."""
    m00, m01, m02, m10, m11, m12 = M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2]
    m20, m21, m22, t0, t1, t2 = M[2, 0], M[2, 1], M[2, 2], t[0], t[1], t[2]
    for i in range(3):  # one row of R per loop over the states (vectorised)
        o = 3 * i * CH
        a_0, a_1, a_2 = src[o:o + CH], src[o + CH:o + 2 * CH], src[o + 2 * CH:o + 3 * CH]
        b_0, b_1, b_2 = dst[o:o + CH], dst[o + CH:o + 2 * CH], dst[o + 2 * CH:o + 3 * CH]
        p_in, p_out = src[(9 + i) * CH:(10 + i) * CH], dst[(9 + i) * CH:(10 + i) * CH]
        for k in range(m):
            a0, a1, a2 = a_0[k], a_1[k], a_2[k]
            p_out[k] = p_in[k] + (a0 * t0 + a1 * t1 + a2 * t2)
            b_0[k] = a0 * m00 + a1 * m10 + a2 * m20
            b_1[k] = a0 * m01 + a1 * m11 + a2 * m21
            b_2[k] = a0 * m02 + a1 * m12 + a2 * m22


@njit(**_OPT)
def _turn(src, dst, cos, sin, m, e):  # noqa: D417
    """The joint's world axis into dst (rows 12-14), and dst's pose: src's turned.

    dst's rows 0-11 are src's pose (rows 0-11 of another buffer: the parent's where the
    joint's placement is the identity, else the placement's result) times Rot(e, q), with
    Rodrigues' Rot = c I + s [e]x + (1 - c) e e^T, c = cos[k], s = sin[k].
    """
    e0, e1, e2 = e[0], e[1], e[2]
    for i in range(3):  # one row of R per loop over the states (vectorised)
        o = 3 * i * CH
        a_0, a_1, a_2 = src[o:o + CH], src[o + CH:o + 2 * CH], src[o + 2 * CH:o + 3 * CH]
        b_0, b_1, b_2 = dst[o:o + CH], dst[o + CH:o + 2 * CH], dst[o + 2 * CH:o + 3 * CH]
        ax = dst[(12 + i) * CH:(13 + i) * CH]
        p_in, p = src[(9 + i) * CH:(10 + i) * CH], dst[(9 + i) * CH:(10 + i) * CH]
        for k in range(m):
            c = cos[k]
            sn = sin[k]
            oc = 1.0 - c
            b0, b1, b2, pk = a_0[k], a_1[k], a_2[k], p_in[k]
            ax[k] = b0 * e0 + b1 * e1 + b2 * e2
            p[k] = pk
            b_0[k] = b0 * (c + oc * e0 * e0) + b1 * (oc * e1 * e0 + sn * e2) \
                + b2 * (oc * e2 * e0 - sn * e1)
            b_1[k] = b0 * (oc * e0 * e1 - sn * e2) + b1 * (c + oc * e1 * e1) \
                + b2 * (oc * e2 * e1 + sn * e0)
            b_2[k] = b0 * (oc * e0 * e2 + sn * e1) + b1 * (oc * e1 * e2 - sn * e0) \
                + b2 * (c + oc * e2 * e2)


@njit
def plain(M, t):  # noqa: D417
    """True where the placement (M (3, 3), t (3,)) is exactly the identity."""
    for i in range(3):
        if t[i] != 0.0:
            return False
        for j in range(3):
            if M[i, j] != (1.0 if i == j else 0.0):
                return False
    return True


@njit(**_OPT)
def _frame(src, body, fb, m, M, t):  # noqa: D417
    """A frame's 18 rows in one pass: src's pose times (M, t), omega_B, v_B + omega_B x (p_F - p_B).

    (One loop over the states reads the parent's pose and the body's twist once and writes
    the frame once; its joints' twists are added by :func:`_add_joints`.)
    """
    m00, m01, m02, m10, m11, m12 = M[0, 0], M[0, 1], M[0, 2], M[1, 0], M[1, 1], M[1, 2]
    m20, m21, m22, t0, t1, t2 = M[2, 0], M[2, 1], M[2, 2], t[0], t[1], t[2]
    for k in range(m):
        a0, a1, a2 = src[k], src[CH + k], src[2 * CH + k]
        b0, b1, b2 = src[3 * CH + k], src[4 * CH + k], src[5 * CH + k]
        c0, c1, c2 = src[6 * CH + k], src[7 * CH + k], src[8 * CH + k]
        p0 = src[9 * CH + k] + (a0 * t0 + a1 * t1 + a2 * t2)
        p1 = src[10 * CH + k] + (b0 * t0 + b1 * t1 + b2 * t2)
        p2 = src[11 * CH + k] + (c0 * t0 + c1 * t1 + c2 * t2)
        fb[k] = a0 * m00 + a1 * m10 + a2 * m20
        fb[CH + k] = a0 * m01 + a1 * m11 + a2 * m21
        fb[2 * CH + k] = a0 * m02 + a1 * m12 + a2 * m22
        fb[3 * CH + k] = b0 * m00 + b1 * m10 + b2 * m20
        fb[4 * CH + k] = b0 * m01 + b1 * m11 + b2 * m21
        fb[5 * CH + k] = b0 * m02 + b1 * m12 + b2 * m22
        fb[6 * CH + k] = c0 * m00 + c1 * m10 + c2 * m20
        fb[7 * CH + k] = c0 * m01 + c1 * m11 + c2 * m21
        fb[8 * CH + k] = c0 * m02 + c1 * m12 + c2 * m22
        fb[9 * CH + k], fb[10 * CH + k], fb[11 * CH + k] = p0, p1, p2
        w0, w1, w2 = body[12 * CH + k], body[13 * CH + k], body[14 * CH + k]
        d0, d1, d2 = p0 - body[9 * CH + k], p1 - body[10 * CH + k], p2 - body[11 * CH + k]
        fb[12 * CH + k], fb[13 * CH + k], fb[14 * CH + k] = w0, w1, w2
        fb[15 * CH + k] = body[15 * CH + k] + (w1 * d2 - w2 * d1)
        fb[16 * CH + k] = body[16 * CH + k] + (w2 * d0 - w0 * d2)
        fb[17 * CH + k] = body[17 * CH + k] + (w0 * d1 - w1 * d0)


@njit(inline="always")
def _joint_twist(fb, step, qd, k, w, v):  # noqa: D417
    """(omega, v) plus the joint's twist at state k: a qdot, (a qdot) x (p_F - o)."""
    a0, a1, a2 = step[12 * CH + k] * qd, step[13 * CH + k] * qd, step[14 * CH + k] * qd
    d0 = fb[9 * CH + k] - step[9 * CH + k]
    d1 = fb[10 * CH + k] - step[10 * CH + k]
    d2 = fb[11 * CH + k] - step[11 * CH + k]
    return ((w[0] + a0, w[1] + a1, w[2] + a2),
            (v[0] + (a1 * d2 - a2 * d1), v[1] + (a2 * d0 - a0 * d2), v[2] + (a0 * d1 - a1 * d0)))


@njit(**_OPT)
def _add_joints(fb, sa, ra, sb, rb, m, two):  # noqa: D417
    """A frame's twist plus joint sa's (rates ra), and with ``two`` then sb's (rates rb)."""
    for k in range(m):
        w = (fb[12 * CH + k], fb[13 * CH + k], fb[14 * CH + k])
        v = (fb[15 * CH + k], fb[16 * CH + k], fb[17 * CH + k])
        w, v = _joint_twist(fb, sa, ra[k], k, w, v)
        if two:
            w, v = _joint_twist(fb, sb, rb[k], k, w, v)
        fb[12 * CH + k], fb[13 * CH + k], fb[14 * CH + k] = w
        fb[15 * CH + k], fb[16 * CH + k], fb[17 * CH + k] = v


@njit(nogil=True)
def _points(fb, x, u, pc, pv, m):  # noqa: D417
    """Eq. (14), (18) on a chunk's frame fb: :func:`gimbalpin.motion._numba.batch_points`'s.

    State k's point x[3j:3j+3] (j = k, or 0 for x (3,): one point for all), d = x_j - p_F;
    pc[3k + i] = (R^T d)_i and pv[3k + i] = (R^T (d x omega - v [+ u_j]))_i (u flat like x,
    or empty). The same operations in the same order (not contracted): the same bits. Each
    loop reads fb at constant offsets (one range to check against its one output), so that
    the compiler vectorises it.
    """
    sx = 3 if x.shape[0] > 3 else 0
    su = 3 if u.shape[0] > 3 else 0
    moving = u.shape[0] > 0
    for k in range(m):
        i = sx * k
        r0, r1, r2 = x[i] - fb[9 * CH + k], x[i + 1] - fb[10 * CH + k], x[i + 2] - fb[11 * CH + k]
        o = 3 * k
        pc[o] = fb[k] * r0 + fb[3 * CH + k] * r1 + fb[6 * CH + k] * r2
        pc[o + 1] = fb[CH + k] * r0 + fb[4 * CH + k] * r1 + fb[7 * CH + k] * r2
        pc[o + 2] = fb[2 * CH + k] * r0 + fb[5 * CH + k] * r1 + fb[8 * CH + k] * r2
    for k in range(m):
        i = sx * k
        r0, r1, r2 = x[i] - fb[9 * CH + k], x[i + 1] - fb[10 * CH + k], x[i + 2] - fb[11 * CH + k]
        w0, w1, w2 = fb[12 * CH + k], fb[13 * CH + k], fb[14 * CH + k]
        r0, r1, r2 = r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0
        r0, r1, r2 = r0 - fb[15 * CH + k], r1 - fb[16 * CH + k], r2 - fb[17 * CH + k]
        if moving:
            j = su * k
            r0, r1, r2 = r0 + u[j], r1 + u[j + 1], r2 + u[j + 2]
        o = 3 * k
        pv[o] = fb[k] * r0 + fb[3 * CH + k] * r1 + fb[6 * CH + k] * r2
        pv[o + 1] = fb[CH + k] * r0 + fb[4 * CH + k] * r1 + fb[7 * CH + k] * r2
        pv[o + 2] = fb[2 * CH + k] * r0 + fb[5 * CH + k] * r1 + fb[8 * CH + k] * r2


@njit(inline="always")
def _put(dst, start, src, o, m, nt):  # noqa: D103 - a chunk's row into the result (._numba_store)
    if nt:
        put_nt(dst, start, src, o, m)
    else:
        put(dst, start, src, o, m)


@njit(nogil=True)
def first_fail(Z, row, m):  # noqa: D417
    """The first k < m with Z[row * CH + k] != 0 (a state failing a check), else -1."""
    fails = 0.0
    for k in range(m):  # (a sum, vectorised: the common case has none)
        fails += Z[row * CH + k]
    if fails > 0.0:
        for k in range(m):
            if Z[row * CH + k] != 0.0:
                return k
    return -1


@njit(nogil=True)
def rows_out(dst, c0, Z, row, m, nt):  # noqa: D417
    """dst[r, c0:c0 + m] = the chunk's row ``row + r`` of Z, for each row r of dst (2-D)."""
    for r in range(dst.shape[0]):
        _put(dst[r], c0, Z, (row + r) * CH, m, nt)


@njit(nogil=True)
def flags_out(dst, c0, Z, row, m):  # noqa: D417
    """dst[r, c0:c0 + m] = (the chunk's row ``row + r`` of Z != 0), for each row r of dst."""
    for r in range(dst.shape[0]):
        d = dst[r]
        for k in range(m):
            d[c0 + k] = Z[(row + r) * CH + k] != 0.0


@njit(nogil=True)
def joints_out(Z, c0, m, nt, Q, QD, CL, clamp, rows, r0, r1):  # noqa: D417
    """A chunk's role joints into the results, and the chain's trig rows of roles r0 .. r1 - 1.

    rows = (angles, trig, clamp flags): Z's first rows of the role joints' angles, of the
    chain's trig rows (cos, sin of role r at 2r, 2r + 1, its rate at 8 + r) and of the clamp
    flags. Q, QD take their first rows (rows_out), CL the flags where ``clamp`` (else it stays
    as the caller allocated it); cos and sin of the roles r0 .. r1 - 1 come from their angles
    (:func:`_sincos`).
    """
    q_row, t_row, c_row = rows
    rows_out(Q, c0, Z, q_row, m, nt)
    rows_out(QD, c0, Z, t_row + 8, m, nt)
    if clamp:
        flags_out(CL, c0, Z, c_row, m)
    for r in range(r0, r1):
        t = (t_row + 2 * r) * CH
        _sincos(Z[(q_row + r) * CH:(q_row + r) * CH + m], m, Z[t:t + CH], Z[t + CH:t + 2 * CH])


@njit(nogil=True)
def chunk_out(Z, rows, roles, c0, m, nt, clamp, buf, chain, want, x, u, Q, QD, CL, frames, PC,
              PV, pts):  # noqa: D417
    """A chunk's results once its core ran: (the first failing state's index or -1, flags).

    Z: the chunk's state buffer, its body the first 18 rows; rows = (verdict, angles, trig,
    clamp flags): Z's rows of the core's verdict and first rows of the others
    (:func:`joints_out`); roles = (r0, r1): the roles whose cos and sin come from their
    angles. Where a state fails (verdict not 0) nothing is written; else the joints
    (:func:`joints_out`) and the chain (:func:`walk`, chain = the chain's arrays from parent
    to support, frames = (RT, P, W, V)), and flags is :func:`walk`'s.
    """
    bad = first_fail(Z, rows[0], m)
    if bad >= 0:
        return c0 + bad, 0
    joints_out(Z, c0, m, nt, Q, QD, CL, clamp, rows[1:], roles[0], roles[1])
    parent, Rs, ts, role, axis, fparent, fR, ft, support = chain
    RT, P, W, V = frames
    t = rows[2] * CH
    return -1, walk(Z[:_ROWS * CH], Z[t:t + 12 * CH], buf, c0, m, nt, parent, Rs, ts, role,
                    axis, fparent, fR, ft, support, want, x, u, RT, P, W, V, PC, PV, pts)


@njit(nogil=True, fastmath={"contract"})
def walk(body, trig, buf, c0, m, nt, parent, Rs, ts, role, axis, fparent, fR, ft, support,
         want, x, u, RT, P, W, V, PC, PV, pts):  # noqa: D417
    """The chain across a chunk of m states (c0 its first), its frames and points written out.

    body: the chunk's body rows; trig: its role joints' rows (cos, sin of role r at rows 2r,
    2r + 1, its rate at row 8 + r); buf: (S + 2) x 18 rows, the steps', a frame's and a
    placement's. The chain's arrays, want, x, u and the outputs as
    :func:`gimbalpin.motion._numba_batch.batch_pass` takes them; pts 6 CH numbers (the points'
    rows). Returns 1 | 2 where a point's position | velocity in C is not finite, else 0.
    """
    S = parent.shape[0]
    fb = buf[S * _ROWS * CH:(S + 1) * _ROWS * CH]
    tmp = buf[(S + 1) * _ROWS * CH:]
    odd_p = odd_v = False
    for s in range(S):
        src = buf[parent[s] * _ROWS * CH:(parent[s] + 1) * _ROWS * CH] if parent[s] >= 0 \
            else body
        dst = buf[s * _ROWS * CH:(s + 1) * _ROWS * CH]
        r = role[s]
        if r < 0:  # a held joint: its placement only
            _place(src, dst, m, Rs[s], ts[s])
            continue
        if not plain(Rs[s], ts[s]):  # (the identity, three of the bundled rig's four: none)
            _place(src, tmp, m, Rs[s], ts[s])
            src = tmp
        _turn(src, dst, trig[2 * r * CH:(2 * r + 1) * CH],
              trig[(2 * r + 1) * CH:(2 * r + 2) * CH], m, axis[s])
    for f in range(fparent.shape[0]):
        slot = want[f]
        if slot < 0:
            continue
        a = fparent[f]
        _frame(buf[a * _ROWS * CH:(a + 1) * _ROWS * CH] if a >= 0 else body, body, fb, m,
               fR[f], ft[f])
        js = [s for s in range(S) if role[s] >= 0 and support[f, role[s]]]
        for j in range(0, len(js), 2):  # its joints' twists, two in a pass, in step order
            sa, sb = js[j], js[min(j + 1, len(js) - 1)]
            _add_joints(fb, buf[sa * _ROWS * CH:(sa + 1) * _ROWS * CH],
                        trig[(8 + role[sa]) * CH:(9 + role[sa]) * CH],
                        buf[sb * _ROWS * CH:(sb + 1) * _ROWS * CH],
                        trig[(8 + role[sb]) * CH:(9 + role[sb]) * CH], m, j + 1 < len(js))
        for i in range(3):
            for c in range(3):
                _put(RT[slot, c, i], c0, fb, (3 * i + c) * CH, m, nt)
            _put(P[slot, i], c0, fb, (9 + i) * CH, m, nt)
            _put(W[slot, i], c0, fb, (12 + i) * CH, m, nt)
            _put(V[slot, i], c0, fb, (15 + i) * CH, m, nt)
        if f == 1 and x.shape[0] > 0:  # the camera's points: eq. (14), (18)
            e = c0 + m
            xs = x[3 * c0:3 * e] if x.shape[0] > 3 else x
            us = u[3 * c0:3 * e] if u.shape[0] > 3 else u
            _points(fb, xs, us, pts[:3 * m], pts[3 * CH:3 * CH + 3 * m], m)
            for k in range(3 * m):  # a NaN or an infinity in them (the caller says which)
                odd_p |= not abs(pts[k]) <= _FMAX
            for k in range(3 * m):
                odd_v |= not abs(pts[3 * CH + k]) <= _FMAX
            _put(PC, 3 * c0, pts, 0, 3 * m, nt)
            _put(PV, 3 * c0, pts, 3 * CH, 3 * m, nt)
    return (1 if odd_p else 0) | (2 if odd_v else 0)
