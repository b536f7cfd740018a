"""The capsule chain's ball-centre locus (:func:`centre_locus_ripple`): its closed form against a
bisection on the distance to the capsule axes, the definition it solves."""
from __future__ import annotations

import numpy as np

from crossval.core.mjcf import load_model
from crossval.systems.butterfly.mjcf_geometry import capsule_axes, centre_locus_ripple
from crossval.systems.butterfly.model import read_params

PATH = "models_xml/butterfly.xml"


def _bisected(model, params, beta):
    """s where the distance from c + s n to the nearest axis segment reaches rho' (60 halvings
    of the 2e-4 m bracket, every segment considered)."""
    A, B, w = capsule_axes(model, params)
    reach = np.sqrt((params.ball_radius + params.edge_radius) ** 2 - w * w)
    c, n = params.outline.contact_point(beta), params.outline.outward_normal(beta)
    lo, hi = np.full(beta.size, params.rho - 1e-4), np.full(beta.size, params.rho + 1e-4)
    AB = B - A
    for _ in range(60):
        s = 0.5 * (lo + hi)
        P = c + s[:, None] * n
        t = np.clip(np.einsum("nkd,kd->nk", P[:, None, :] - A, AB) / np.sum(AB * AB, axis=1),
                    0.0, 1.0)
        d = np.linalg.norm(P[:, None, :] - (A + t[..., None] * AB), axis=-1).min(axis=1)
        lo, hi = np.where(d < reach, s, lo), np.where(d < reach, hi, s)
    return 0.5 * (lo + hi) - params.rho


def test_the_closed_form_locus_is_the_bisected_one():
    model = load_model(PATH)
    params = read_params(model, PATH)
    beta, ripple = centre_locus_ripple(model, params, n_samples=600)
    picked = np.arange(0, 600, 3)
    expected = _bisected(model, params, beta[picked])
    assert np.abs(expected).max() > 1e-7                     # the chords' ripple, not zero
    np.testing.assert_allclose(ripple[picked], expected, rtol=0, atol=1e-16)
