"""One rule for a zone's initial void ratio (fvm.material.measures.initial_void_ratios), every engine's."""
import numpy as np
import pytest

from fvm.material.measures import initial_void_ratios, void_ratio


def test_from_either_density_the_conversion_s_numbers():
    dr = np.array([0.25, 0.6, 0.9])
    assert np.array_equal(initial_void_ratios(3, relative_density=dr), void_ratio(dr))
    assert np.array_equal(initial_void_ratios(3, dr, e_min=0.557, e_max=0.969), void_ratio(dr, 0.557, 0.969))
    assert np.array_equal(initial_void_ratios(2, void_ratio=0.7), [0.7, 0.7])


@pytest.mark.parametrize("given, match", [({}, "exactly one"), ({"relative_density": 0.5, "void_ratio": 0.7}, "exactly one"),
                                          ({"relative_density": 1.2}, r"in \[0, 1\], got 1.2"),
                                          ({"void_ratio": [0.7, -1.0]}, "> 0, got -1.0")])
def test_the_errors_name_the_caller_and_the_value(given, match):
    with pytest.raises(ValueError, match=f"Pool.initialize: .*{match}"):
        initial_void_ratios(2, **given, who="Pool.initialize")
