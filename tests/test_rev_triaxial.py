"""Drained triaxial compression on a REV through the shared element-test driver (fvm.lab.element_test):
a dense packing peaks and dilates, a loose one contracts (300-sphere periodic REVs, I ~ 3e-3)."""
import pytest

from rev_yade import testing

pytestmark = [pytest.mark.yade, pytest.mark.slow]


def _triaxial(e0):
    return testing.drained_triaxial("periodic", e0, max_strain=0.10, increment=2e-4)   # I ~ 3e-3


@pytest.mark.parametrize("e0, dense", [(0.62, True), (testing.WALL_E0, False)])
def test_drained_triaxial_dense_peaks_and_dilates_loose_contracts(e0, dense):
    r = _triaxial(e0)
    q, ev, ea = r.q, r.eps_v, r.eps_a
    assert ea[-1] >= 0.099
    assert r.servo_error < 0.1                       # driver's stress servo on a noisy 300-sphere REV
    sigma3 = r.p - q / 3                             # drained: sigma_3 held at 100 kPa on average
    assert abs(sigma3[ea > 0.01].mean() - 100e3) < 2e3
    end = ea > 0.08
    if dense:
        assert q.max() > 1.1 * q[end].mean()          # softening after a peak
        assert ev[-1] < 0 and ev[-1] < ev.max() - 0.005  # net dilation (eps_v contraction-positive)
    else:
        assert ev[-1] > 0.005                          # net contraction
        assert q[~end].max() <= 1.1 * q[end].mean()    # no peak above the end's level (dense's test reversed;
        #                                               # q may still rise at 10 %: its max is then at the end)
