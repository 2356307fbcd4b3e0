"""Tests of edwards.dem.certificate: the fast path equals dense and the general method."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from edwards import dem
from edwards.dem import certificate as cert


@pytest.fixture(scope="module")
def packing():
    return dem.pack(400, 1.0, 1.5, 1e-4, 5, certify=False).packing


def hessian_of(pk):
    c = dem.contact_list(pk.positions, pk.radii, dem.Cell.from_walls(pk.walls))
    return dem.hessian_from_contacts(pk.n_grains, c, ~pk.rattler)


def general_method(H, k=6):
    """The certificate before the fast path: shift-invert about -1e-3 mean |H_ii|."""
    shift = cert.FAR_SHIFT * abs(H.diagonal()).mean()
    v0 = np.random.default_rng(0).standard_normal(H.shape[0])
    return np.sort(
        spla.eigsh(H.tocsc(), k=k, sigma=shift, which="LM", v0=v0, return_eigenvectors=False)
    )


def test_lowest_eigenvalues_equal_dense_and_general_method(packing):
    H = hessian_of(packing)
    fast = dem.lowest_eigenvalues(H, 6)
    dense = np.linalg.eigvalsh(H.toarray())[:6]
    assert fast[0] > 0
    # the stated tolerance: relative 1e-9 of each eigenvalue (ARPACK tol 1e-10)
    np.testing.assert_allclose(fast, dense, rtol=1e-9, atol=0)
    np.testing.assert_allclose(fast, general_method(H), rtol=1e-9, atol=0)
    assert np.array_equal(fast, dem.lowest_eigenvalues(H, 6))  # deterministic


def test_negative_eigenvalues_take_the_general_path(packing):
    # H - c I has eigenvalues below zero: the inertia of the pivots sends it to the general
    # method, which still returns the lowest ones
    H = hessian_of(packing)
    dense = np.linalg.eigvalsh(H.toarray())
    c = 0.5 * (dense[2] + dense[3])
    Hs = (H - c * sp.identity(H.shape[0])).tocsr()
    lu = cert._ldl_pivoted_lu(Hs.tocsc(), cert.NEAR_SHIFT * abs(Hs.diagonal()).mean())
    assert np.sum(lu.U.diagonal() < 0) == 3  # Sylvester: three eigenvalues below the shift
    got = dem.lowest_eigenvalues(Hs, 6)
    np.testing.assert_allclose(got, dense[:6] - c, rtol=1e-8, atol=1e-12)


def test_certificate_of_a_floppy_system_is_not_positive():
    # a free disc between two walls-less neighbours: singular Hessian, zero eigenvalue found
    H = sp.diags(np.r_[0.0, np.linspace(1.0, 2.0, 39)]).tocsr()
    got = dem.lowest_eigenvalues(H, 3)
    assert abs(got[0]) < 1e-12 and got[1] == pytest.approx(1.0)


def test_unstable_mode_is_the_lowest_eigenpair(packing):
    """The mode the protocol leaves a saddle along: the dense lowest eigenpair of the
    non-rattlers' Hessian (eigenvalue and direction), zero on rattlers, unit norm, fixed sign."""
    c = dem.contact_list(packing.positions, packing.radii, dem.Cell.from_walls(packing.walls))
    val, mode = cert.unstable_mode(packing.n_grains, c, packing.rattler)
    H = hessian_of(packing).toarray()
    vals, vecs = np.linalg.eigh(H)
    assert val == pytest.approx(vals[0], rel=1e-9)
    assert mode.shape == (packing.n_grains, 2) and np.all(mode[packing.rattler] == 0)
    v = mode[~packing.rattler].ravel()
    assert np.linalg.norm(v) == pytest.approx(1.0, rel=1e-12)
    assert abs(v @ vecs[:, 0]) == pytest.approx(1.0, rel=1e-8)
    np.testing.assert_allclose(H @ v, val * v, atol=1e-10 * abs(H).max())
    assert v[np.argmax(np.abs(v))] > 0
    again = cert.unstable_mode(packing.n_grains, c, packing.rattler)[1]
    assert np.array_equal(mode, again)


def test_a_saddle_is_left_along_its_mode_and_certified(monkeypatch):
    """A certificate with a negative eigenvalue is not written as blocked: the protocol
    displaces the grains along the unstable mode and relaxes again, and the packing it
    returns is blocked with a positive certificate; a saddle that stays one fails the pack."""
    from edwards.dem import protocol

    real = protocol.stability_eigenvalues
    calls = []

    def first_a_saddle(n, c, rattler, k=6):
        vals = real(n, c, rattler, k)
        calls.append(vals[0])
        return np.r_[-abs(vals[0]), vals[1:]] if len(calls) == 1 else vals

    monkeypatch.setattr(protocol, "stability_eigenvalues", first_a_saddle)
    res = dem.pack(150, 1.0, 1.5, 1e-3, 2)
    assert len(calls) == 2 and res.eigenvalues[0] > 0
    assert res.packing.attrs["protocol"].endswith("1 saddle escape(s)")
    assert res.packing.attrs["lowest_eigenvalue"] == res.eigenvalues[0]
    assert res.packing.attrs["max_force_ratio"] <= 1e-9

    monkeypatch.setattr(
        protocol,
        "stability_eigenvalues",
        lambda n, c, rattler, k=6: np.r_[-1.0, real(n, c, rattler, k)[1:]],
    )
    with pytest.raises(dem.PackingError, match=r"seed 2: still a saddle after 3 escapes"):
        dem.pack(150, 1.0, 1.5, 1e-3, 2)
