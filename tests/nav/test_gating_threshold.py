"""The χ² gate threshold (eq. 4.25) is the χ² quantile: SciPy's distribution gives the same number bit for bit
(the gate computes it through scipy.special, which imports faster), and two degrees of freedom have the closed
form −2 ln(1 − p) (the χ²₂ distribution is exponential with mean 2)."""

import math

import pytest
from scipy.stats import chi2

from uavgnc.nav.gating import chi2_threshold


@pytest.mark.parametrize("dof", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("probability", [0.5, 0.9, 0.95, 0.99, 0.997, 0.9999])
def test_threshold_is_scipys_chi2_quantile(dof, probability):
    assert chi2_threshold(dof, probability) == float(chi2.ppf(probability, dof))


@pytest.mark.parametrize("probability", [0.9, 0.99, 0.999])
def test_two_dof_closed_form(probability):
    assert chi2_threshold(2, probability) == pytest.approx(-2.0 * math.log(1.0 - probability), rel=1e-12)


def test_textbook_value_and_bad_arguments():
    assert chi2_threshold(1, 0.95) == pytest.approx(3.841458820694124, rel=1e-12)  # 1.959964² (z of 97.5 %)
    with pytest.raises(ValueError, match="dof >= 1"):
        chi2_threshold(0, 0.95)
    with pytest.raises(ValueError, match="probability"):
        chi2_threshold(2, 1.0)
