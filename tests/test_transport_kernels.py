"""The accumulation kernels of the transport solvers against an independent numpy computation.

``kernels._accumulate`` (Z = 4) and ``mixture._accumulate`` (any Z) histogram the weighted
contact ends of every state of one iteration; here the same histograms and moments are built
with ``np.add.at`` from the definitions (bin masses, cloud-in-cell between bin centres, with and
without the faded edge), on random states that put contacts below the first bin centre, in the
interior, in the faded last half bin and beyond the grid. Not a timing (that is
``perf/bench_accumulate.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from edwards.transport import kernels, mixture

NF, NPHI, NX, NS, NT = 12, 3, 10, 8, 9
DF, DX, DT = 0.25, 0.3, 0.4


def cic_reference(f, p, w, df, nf, nphi, fade_edge):
    """(hcic, hsq) (nf, nphi): weight ``w`` of contacts at forces ``f`` in columns ``p``
    shared linearly between the two nearest bin centres (all of it in bin 0 below the first
    centre; beyond the last centre left out, or faded linearly to 0 at ``nf`` bin centres)."""
    x = f / df - 0.5
    lo = np.floor(x).astype(np.int64)
    r = x - lo
    w_lo, w_hi = (1.0 - r) * w, r * w
    below, inner = x <= 0, (x > 0) & (x < nf - 1)
    edge = (x >= nf - 1) & (x < nf) & fade_edge
    hc, hq = np.zeros((nf, nphi)), np.zeros((nf, nphi))
    for sel, j, v in (
        (below, np.zeros_like(lo), w),
        (inner, lo, w_lo),
        (inner, lo + 1, w_hi),
        (edge, np.full_like(lo, nf - 1), (nf - x) * w),
    ):
        np.add.at(hc, (j[sel], p[sel]), v[sel])
        np.add.at(hq, (j[sel], p[sel]), v[sel] ** 2)
    return hc, hq


def binned(v, width, n, w):
    """Masses of ``v`` on ``n`` bins of ``width`` from 0 (values beyond dropped)."""
    j = np.floor(v / width).astype(np.int64)
    keep = (j >= 0) & (j < n)
    return np.bincount(j[keep], weights=w[keep], minlength=n)


def states(rng, F=40, L=16):
    """Random weights (fabric totals 1/F), loads and ray forces whose contacts span every
    region of the force grid (f/<f> from 0 to beyond NF * DF)."""
    W = rng.random((F, L))
    W /= W.sum(axis=1, keepdims=True) * F
    t = rng.gamma(2.0, 1.0, (F, L))
    u = rng.random((F, L))
    rf = rng.random((F, 2, 4)) ** 3 * 3.0
    rs = rng.uniform(-1, 1, (F, 2))
    phib = rng.integers(0, NPHI, (F, 4))
    cabs = rng.random((F, 4))
    return W, t, u, rf, rs, phib, cabs


def z4_reference(W, t, u, rf, rs, phib, cabs, fade_edge):
    """Every output of ``kernels._accumulate`` from its definition (its docstring)."""
    ends = 0.25 * W[..., None] * np.ones(4)
    f_raw = (t * u)[..., None] * rf[:, None, 0, :] + (t * (1 - u))[..., None] * rf[:, None, 1, :]
    mf = float(np.sum(ends * f_raw))
    mt = float(np.sum(W * t))
    f = (f_raw / mf).ravel()
    p = np.broadcast_to(phib[:, None, :], f_raw.shape).ravel()
    we = ends.ravel()
    j = np.floor(f / DF).astype(np.int64)
    hfp = np.zeros((NF, NPHI))
    np.add.at(hfp, (j[j < NF], p[j < NF]), we[j < NF])
    hcic, hsq = cic_reference(f, p, we, DF, NF, NPHI, fade_edge)
    hx = binned(f * np.broadcast_to(cabs[:, None, :], f_raw.shape).ravel(), DX, NX, we)
    s = u * rs[:, :1] + (1 - u) * rs[:, 1:2]
    js = np.clip(np.floor((s + 1) / (2.0 / NS)).astype(np.int64), 0, NS - 1)
    hs = np.bincount(js.ravel(), weights=W.ravel(), minlength=NS)
    tn = t / mt
    ht = binned(tn.ravel(), DT, NT, W.ravel())
    mom = np.array(
        [
            np.sum(W * s * s),
            np.sum(W * tn),
            np.sum(W * tn * tn),
            np.sum(W * np.log(tn)),
            np.sum(W * s),
            we[j >= NF].sum(),
        ]
    )
    return hfp, hcic, hsq, hx, hs, ht, mom, mf, mt


@pytest.mark.parametrize("fade_edge", [False, True])
def test_z4_accumulate_matches_numpy_reference(fade_edge):
    rng = np.random.default_rng(7)
    args = states(rng)
    got = kernels._accumulate(*args, DF, NF, NPHI, DX, NX, NS, DT, NT, fade_edge)
    want = z4_reference(*args, fade_edge)
    names = ("hfp", "hcic", "hsq", "hx", "hs", "ht", "mom", "mf", "mt")
    for name, g, w in zip(names, got, want):
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-15, err_msg=name)
    # the draw reaches every branch of the deposit: below the first centre, the faded last
    # half bin and beyond the grid
    W, t, u, rf = args[:4]
    f = (
        (t * u)[..., None] * rf[:, None, 0, :] + (t * (1 - u))[..., None] * rf[:, None, 1, :]
    ) / got[7]
    x = f / DF - 0.5
    assert (x <= 0).any() and ((x >= NF - 1) & (x < NF)).any() and (x >= NF).any()


def test_mixture_accumulate_matches_numpy_reference():
    rng = np.random.default_rng(11)
    F, L, Z = 30, 12, 5
    W = rng.random((F, L))
    W /= W.sum(axis=1, keepdims=True) * F
    t = rng.gamma(3.0, 1.0, (F, L))
    phi = rng.random((F, L, Z)) ** 3 * 2.0
    phib = rng.integers(0, NPHI, (F, Z))
    cabs = rng.random((F, Z))
    s = rng.uniform(-1, 1, (F, L))
    mf, end_w = 1.3, 0.37
    hfp, hcic, hsq = (np.zeros((NF, NPHI)) for _ in range(3))
    hx, hfz = np.zeros(NX), np.zeros(NF)
    hs, ht, mom, mt = mixture._accumulate(
        W,
        t,
        phi,
        phib,
        cabs,
        s,
        mf,
        end_w,
        DF,
        NF,
        NPHI,
        DX,
        NX,
        NS,
        DT,
        NT,
        hfp,
        hcic,
        hsq,
        hx,
        hfz,
    )
    f = (t[..., None] * phi / mf).ravel()
    p = np.broadcast_to(phib[:, None, :], phi.shape).ravel()
    we = (end_w * np.broadcast_to(W[..., None], phi.shape)).ravel()
    j = np.floor(f / DF).astype(np.int64)
    assert (j >= NF).any() and (f / DF - 0.5 <= 0).any()
    ref_hfp = np.zeros((NF, NPHI))
    np.add.at(ref_hfp, (j[j < NF], p[j < NF]), we[j < NF])
    ref_hcic, ref_hsq = cic_reference(f, p, we, DF, NF, NPHI, False)
    wz = np.broadcast_to(W[..., None] / Z, phi.shape).ravel()
    mt_ref = np.sum(W * t)
    tn = t / mt_ref
    js = np.clip(np.floor((s + 1) / (2.0 / NS)).astype(np.int64), 0, NS - 1)
    for g, w in (
        (hfp, ref_hfp),
        (hcic, ref_hcic),
        (hsq, ref_hsq),
        (hx, binned(f * np.broadcast_to(cabs[:, None, :], phi.shape).ravel(), DX, NX, we)),
        (hfz, binned(f, DF, NF, wz)),
        (hs, np.bincount(js.ravel(), weights=W.ravel(), minlength=NS)),
        (ht, binned(tn.ravel(), DT, NT, W.ravel())),
        (
            mom,
            [
                np.sum(W * s * s),
                np.sum(W * tn),
                np.sum(W * tn * tn),
                np.sum(W * np.log(tn)),
                np.sum(W * s),
            ],
        ),
        (mt, mt_ref),
    ):
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    "x, fade, want",
    [
        (-0.3, False, (0, 0, 1.0, 0.0)),
        (0.0, True, (0, 0, 1.0, 0.0)),
        (2.25, False, (2, 3, 0.75, 0.25)),
        (10.999, False, (10, 11, 0.001, 0.999)),
        (11.25, False, (0, 0, 0.0, 0.0)),
        (11.25, True, (11, 11, 0.75, 0.0)),
        (12.5, True, (0, 0, 0.0, 0.0)),
    ],
)
def test_cic_split_shares(x, fade, want):
    got = kernels._cic_split(x, NF, fade)
    assert tuple(int(v) for v in got[:2]) == want[:2]
    assert got[2:] == pytest.approx(want[2:], abs=1e-12)
