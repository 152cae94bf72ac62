"""Compiled loops over zones and tetrahedra: geometry, zone velocity gradients, nodal forces.

Per tetrahedron t with nodes l: velocity gradient L_t = sum_l v^l (x) b^l with b^l = grad N_l
(the FLAC3D form -1/(3V) sum_l v^l (x) n^l S^l, n^l the outward normal of the face opposite node
l); nodal force on l: F^l = -w V sigma . b^l = w sigma . n^l S^l / 3. Mixed discretisation: the
volumetric part of L_t is replaced by its volume average over the tet's overlay (``group``).
Zone values are volume averages over all tets of the zone with overlay weights w; since the mixed
correction averages to zero over a group, L_zone = sum_k v^k (x) bbar^k over the zone's nodes k,
with bbar the weighted, volume-averaged gradients (computed once per geometry).
Tets are stored group by group (``group_ptr``, CSR), groups zone by zone.
"""
from __future__ import annotations

import numba as nb
import numpy as np

jit = nb.njit(cache=True, fastmath=True, error_model="numpy")


@jit
def tet_geometry(x, tets):
    """Shape-function gradients b[nt,4,3] (1/m) and volumes V[nt] (m^3)."""
    nt = tets.shape[0]
    b = np.empty((nt, 4, 3))
    vol = np.empty(nt)
    for t in range(nt):
        p0 = tets[t, 0]
        a00, a01, a02 = x[tets[t, 1], 0] - x[p0, 0], x[tets[t, 1], 1] - x[p0, 1], x[tets[t, 1], 2] - x[p0, 2]
        a10, a11, a12 = x[tets[t, 2], 0] - x[p0, 0], x[tets[t, 2], 1] - x[p0, 1], x[tets[t, 2], 2] - x[p0, 2]
        a20, a21, a22 = x[tets[t, 3], 0] - x[p0, 0], x[tets[t, 3], 1] - x[p0, 1], x[tets[t, 3], 2] - x[p0, 2]
        det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
        vol[t] = det / 6.0
        inv = 1.0 / det
        # rows l = 1..3 of b are the columns of J^{-1} (J rows are the edges from node 0)
        b[t, 1, 0] = (a11 * a22 - a12 * a21) * inv
        b[t, 2, 0] = (a02 * a21 - a01 * a22) * inv
        b[t, 3, 0] = (a01 * a12 - a02 * a11) * inv
        b[t, 1, 1] = (a12 * a20 - a10 * a22) * inv
        b[t, 2, 1] = (a00 * a22 - a02 * a20) * inv
        b[t, 3, 1] = (a02 * a10 - a00 * a12) * inv
        b[t, 1, 2] = (a10 * a21 - a11 * a20) * inv
        b[t, 2, 2] = (a01 * a20 - a00 * a21) * inv
        b[t, 3, 2] = (a00 * a11 - a01 * a10) * inv
        for c in range(3):
            b[t, 0, c] = -(b[t, 1, c] + b[t, 2, c] + b[t, 3, c])
    return b, vol


@jit
def zone_gradients(tets, b, vol, weight, tet_zone, zone_nodes, n_zones):
    """bbar[nz,8,3]: volume-averaged weighted shape-function gradients of each zone's nodes
    (zone_nodes[nz,8], tetrahedral zones padded with their first node and zero gradients), and
    zone volumes [nz]."""
    bbar = np.zeros((n_zones, zone_nodes.shape[1], 3))
    zvol = np.zeros(n_zones)
    for t in range(tets.shape[0]):
        z = tet_zone[t]
        wv = weight[t] * vol[t]
        zvol[z] += wv
        for l in range(4):
            n = tets[t, l]
            for k in range(zone_nodes.shape[1]):
                if zone_nodes[z, k] == n:
                    for c in range(3):
                        bbar[z, k, c] += wv * b[t, l, c]
                    break
    for z in range(n_zones):
        for k in range(zone_nodes.shape[1]):
            for c in range(3):
                bbar[z, k, c] /= zvol[z]
    return bbar, zvol


@jit
def zone_velocity_gradient(v, zone_nodes, bbar):
    """Zone velocity gradients L[nz,3,3] (1/s) from nodal velocities v[nn,3] (m/s)."""
    nz, nk = zone_nodes.shape
    L = np.zeros((nz, 3, 3))
    for z in range(nz):
        for k in range(nk):
            n = zone_nodes[z, k]
            for i in range(3):
                vi = v[n, i]
                for j in range(3):
                    L[z, i, j] += vi * bbar[z, k, j]
    return L


@jit
def zone_forces(stress, zone_nodes, bbar, zvol, n_nodes):
    """Nodal forces F[nn,3] (N) of one stress per zone (Pa, tension +), no hourglass stiffness."""
    F = np.zeros((n_nodes, 3))
    nz, nk = zone_nodes.shape
    for z in range(nz):
        for k in range(nk):
            n = zone_nodes[z, k]
            for i in range(3):
                acc = stress[z, i, 0] * bbar[z, k, 0] + stress[z, i, 1] * bbar[z, k, 1] + stress[z, i, 2] * bbar[z, k, 2]
                F[n, i] -= zvol[z] * acc
    return F


@jit
def tet_forces(stress, tet_stress, L_zone, v, tets, b, vol, weight, tet_zone, group_ptr, bulk, shear, dt, n_nodes):
    """Nodal forces F[nn,3] of zone stress plus each tet's elastic stress of its deviation from the
    zone strain rate (hourglass stiffness: FLAC3D keeps one stress per tet; with one material state
    per zone this keeps the sub-zone modes stiff). Updates tet_stress[nt,3,3] in place."""
    F = np.zeros((n_nodes, 3))
    Lg = np.empty((8, 3, 3))
    vl = np.empty((4, 3))
    sig = np.empty((3, 3))
    for g in range(group_ptr.shape[0] - 1):
        t0, t1 = group_ptr[g], group_ptr[g + 1]
        gv, gdiv = 0.0, 0.0
        for t in range(t0, t1):
            for l in range(4):
                n = tets[t, l]
                vl[l, 0], vl[l, 1], vl[l, 2] = v[n, 0], v[n, 1], v[n, 2]
            k = t - t0
            for i in range(3):
                for j in range(3):
                    Lg[k, i, j] = (vl[0, i] * b[t, 0, j] + vl[1, i] * b[t, 1, j]
                                   + vl[2, i] * b[t, 2, j] + vl[3, i] * b[t, 3, j])
            gv += vol[t]
            gdiv += vol[t] * (Lg[k, 0, 0] + Lg[k, 1, 1] + Lg[k, 2, 2])
        mean_div = gdiv / gv
        for t in range(t0, t1):
            z = tet_zone[t]
            k = t - t0
            corr = (mean_div - (Lg[k, 0, 0] + Lg[k, 1, 1] + Lg[k, 2, 2])) / 3.0
            tr = mean_div - (L_zone[z, 0, 0] + L_zone[z, 1, 1] + L_zone[z, 2, 2])
            g2 = 2.0 * shear[z] * dt
            lam = (bulk[z] - 2.0 * shear[z] / 3.0) * tr * dt
            for i in range(3):
                for j in range(3):
                    d = 0.5 * (Lg[k, i, j] + Lg[k, j, i] - L_zone[z, i, j] - L_zone[z, j, i])
                    if i == j:
                        tet_stress[t, i, j] += g2 * (d + corr) + lam
                    else:
                        tet_stress[t, i, j] += g2 * d
                    sig[i, j] = stress[z, i, j] + tet_stress[t, i, j]
            wv = weight[t] * vol[t]
            for l in range(4):
                n = tets[t, l]
                b0, b1, b2 = b[t, l, 0], b[t, l, 1], b[t, l, 2]
                for i in range(3):
                    F[n, i] -= wv * (sig[i, 0] * b0 + sig[i, 1] * b1 + sig[i, 2] * b2)
    return F


@jit
def zone_update(L, dt, strain):
    """Split L[nz,3,3] into strain rate D and spin W; strain += D dt. Returns (D, W)."""
    nz = L.shape[0]
    D = np.empty_like(L)
    W = np.empty_like(L)
    for z in range(nz):
        for i in range(3):
            for j in range(3):
                d = 0.5 * (L[z, i, j] + L[z, j, i])
                D[z, i, j] = d
                W[z, i, j] = L[z, i, j] - d
                strain[z, i, j] += d * dt
    return D, W


@jit
def total_stress(effective, D, dt, pore_pressure, biot_modulus, biot_coefficient, visc, bulk, shear):
    """Undrained pore pressure update dp = -M alpha tr(D) dt (in place; M = 0: dry or held), then
    total stress effective - alpha p I + visc (K tr(D) I + 2 G dev D) (Pa, tension +), the last
    term being the stiffness-proportional Rayleigh stress (visc = a1 in s, 0 for none)."""
    nz = effective.shape[0]
    out = np.empty_like(effective)
    for z in range(nz):
        tr = D[z, 0, 0] + D[z, 1, 1] + D[z, 2, 2]
        pore_pressure[z] -= biot_modulus[z] * biot_coefficient[z] * tr * dt
        iso = -biot_coefficient[z] * pore_pressure[z] + visc * (bulk[z] - 2.0 * shear[z] / 3.0) * tr
        g2 = 2.0 * visc * shear[z]
        for i in range(3):
            for j in range(3):
                out[z, i, j] = effective[z, i, j] + g2 * D[z, i, j] + (iso if i == j else 0.0)
    return out


@jit
def advance(v, F_internal, F_external, node_mass, mass, gravity, dashpot, fixed, tie, tied, local, mass_damping,
            dt):
    """Central difference v(t+dt/2) from v(t-dt/2) for every DOF (mass, dashpot [nn,3], summed over
    tie groups when ``tied``): F = F_internal + F_external + m_node g, summed over the tie group,
    minus local damping local |F| sign(v) and mass-proportional damping a0 m v, with implicit
    dashpots: v_new = ((m/dt - c/2) v + F) / (m/dt + c/2); 0 on fixed DOFs. Returns v_new."""
    nn = v.shape[0]
    F = np.empty((nn, 3))
    for n in range(nn):
        for d in range(3):
            F[n, d] = F_internal[n, d] + F_external[n, d] + node_mass[n] * gravity[d]
    if tied:
        group = np.zeros((nn, 3))
        for n in range(nn):
            for d in range(3):
                group[tie[n, d], d] += F[n, d]
        for n in range(nn):
            for d in range(3):
                F[n, d] = group[tie[n, d], d]
    out = np.empty_like(v)
    for n in range(nn):
        for d in range(3):
            if fixed[n, d]:
                out[n, d] = 0.0
                continue
            vel = v[n, d]
            f = F[n, d] - mass_damping * mass[n, d] * vel
            if local > 0.0 and vel != 0.0:
                f -= local * abs(F[n, d]) * (1.0 if vel > 0.0 else -1.0)
            mdt = mass[n, d] / dt
            c = 0.5 * dashpot[n, d]
            out[n, d] = ((mdt - c) * vel + f) / (mdt + c)
    return out


@jit
def tet_heights(x, tets):
    """Smallest height of each tetrahedron (m): 3 V / largest face area."""
    nt = tets.shape[0]
    h = np.empty(nt)
    for t in range(nt):
        p = x[tets[t]]
        a1 = p[1] - p[0]
        a2 = p[2] - p[0]
        a3 = p[3] - p[0]
        vol = abs(a1[0] * (a2[1] * a3[2] - a2[2] * a3[1]) - a1[1] * (a2[0] * a3[2] - a2[2] * a3[0])
                  + a1[2] * (a2[0] * a3[1] - a2[1] * a3[0])) / 6.0
        amax = 0.0
        for f in range(4):
            e1 = p[(f + 2) % 4] - p[(f + 1) % 4]
            e2 = p[(f + 3) % 4] - p[(f + 1) % 4]
            cx = e1[1] * e2[2] - e1[2] * e2[1]
            cy = e1[2] * e2[0] - e1[0] * e2[2]
            cz = e1[0] * e2[1] - e1[1] * e2[0]
            amax = max(amax, 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz))
        h[t] = 3.0 * vol / amax
    return h


@jit
def tied_sum(values, tie, n):
    """Sum values[nn,3] over tie groups and broadcast back (tie[nn,3]: each DOF's group representative)."""
    acc = np.zeros((n, 3))
    for i in range(values.shape[0]):
        for d in range(3):
            acc[tie[i, d], d] += values[i, d]
    out = np.empty_like(values)
    for i in range(values.shape[0]):
        for d in range(3):
            out[i, d] = acc[tie[i, d], d]
    return out


@nb.njit(cache=True, error_model="numpy")   # no fastmath: the finiteness check must survive
def darcy_substeps(p, face_a, face_b, face_T, g_ab, bzone, bT, bp, bg, source, storage, dt, n):
    """n explicit fluid sub-steps of dt (s) of dp = storage (source - sum of outward fluxes) dt, in
    place on the zone pore pressures p [nz] (Pa): interior flux T (p_a - p_b + g_ab) from a to b,
    drained-face flux bT (p_z - bp + bg) out of its zone (T in m3/(s Pa), g terms in Pa), prescribed
    inflow ``source`` (m3/s) and storage = M / V (Pa/m3). Returns whether every p is finite."""
    nz = p.shape[0]
    net = np.empty(nz)
    for _ in range(n):
        for z in range(nz):
            net[z] = source[z]
        for f in range(face_a.shape[0]):
            a, b = face_a[f], face_b[f]
            q = face_T[f] * (p[a] - p[b] + g_ab[f])
            net[a] -= q
            net[b] += q
        for f in range(bzone.shape[0]):
            z = bzone[f]
            net[z] -= bT[f] * (p[z] - bp[f] + bg[f])
        for z in range(nz):
            p[z] += storage[z] * net[z] * dt
    finite = True
    for z in range(nz):
        if not np.isfinite(p[z]):
            finite = False
    return finite


@nb.njit(cache=True, error_model="numpy")
def band_lu(ab, b):
    """In-place LU factors (no pivoting: for diagonally dominant matrices) of a band matrix stored as
    ab[i, b + j - i] = A[i, j] for |i - j| <= b: unit lower factor below the diagonal, upper on and above."""
    n = ab.shape[0]
    for k in range(n):
        pivot = ab[k, b]
        for i in range(k + 1, min(n, k + b + 1)):
            factor = ab[i, b + k - i] / pivot
            ab[i, b + k - i] = factor
            if factor != 0.0:
                for j in range(k + 1, min(n, k + b + 1)):
                    ab[i, b + j - i] -= factor * ab[k, b + j - k]


@nb.njit(cache=True, error_model="numpy")   # no fastmath: the finiteness check must survive
def implicit_pressure(p, D, dt, biot_modulus, biot_coefficient, shift, order, lu, b):
    """One backward-Euler step of the storage equation over the mechanical step dt (s), in place on
    the zone pore pressures p [nz] (Pa): (I + dt S L) p_new = p - M alpha tr(D) dt - shift, with the
    undrained increment of the strain rate D [nz,3,3] inside the solve, ``lu`` the band factors of
    I + dt S L in the zone order ``order`` (:func:`band_lu`) and ``shift`` = dt S (gravity, drained
    and inflow terms). Returns whether every p is finite."""
    n = p.shape[0]
    x = np.empty(n)
    for i in range(n):
        z = order[i]
        tr = D[z, 0, 0] + D[z, 1, 1] + D[z, 2, 2]
        x[i] = p[z] - biot_modulus[z] * biot_coefficient[z] * tr * dt - shift[z]
    for i in range(n):
        s = x[i]
        for j in range(max(0, i - b), i):
            s -= lu[i, b + j - i] * x[j]
        x[i] = s
    finite = True
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, min(n, i + b + 1)):
            s -= lu[i, b + j - i] * x[j]
        x[i] = s / lu[i, b]
        p[order[i]] = x[i]
        if not np.isfinite(x[i]):
            finite = False
    return finite
