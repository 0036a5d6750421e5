#!/usr/bin/env python3
"""The reproduction page's own analyses on synthetic data with known answers (label unit):
pressure_slope.slope_at_phi_c (B as the slope of Pi at phi_c, Lim:Pi) and pipeline.slip_summary
(the plates' slip from u(z), Eq:u). Usage: reproduction_scripts_test.py SCRIPTS_DIR"""
import math
import os
import random
import sys
import unittest

sys.path.insert(0, sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..",
                                                                          "scripts", "reproduction"))
import pipeline  # noqa: E402
import pressure_slope  # noqa: E402


def convex_pressure(phi_c, B, C, noise, seed=7):
    """Pi = B x + C x^2 (x = phi0 - phi_c) on 3 seeds per level with relative noise; unjammed below phi_c,
    and one level just above phi_c where one seed of three has not jammed (finite-size rounding)."""
    rng = random.Random(seed)
    points = []
    for k in range(9):
        phi0 = phi_c - 0.02 + 0.01 * k
        for s in range(3):
            x = phi0 - phi_c
            P = (B * x + C * x * x) * (1 + noise * rng.gauss(0, 1)) if x > 0 else 1e-9
            points.append((phi0, P))
    points.append((phi_c + 0.002, 1e-9))
    points += [(phi_c + 0.002, B * 0.002), (phi_c + 0.002, B * 0.002)]
    return points


class PressureSlope(unittest.TestCase):
    def test_slope_at_phi_c_recovers_B_where_the_linear_fit_overshoots(self):
        got = pressure_slope.slope_at_phi_c(convex_pressure(0.834, 0.4, 2.0, 0.01))
        self.assertAlmostEqual(got["B"], 0.4, delta=0.03)
        self.assertLessEqual(got["B_low"], 0.4)
        self.assertGreaterEqual(got["B_high"], 0.4)
        self.assertAlmostEqual(got["phi_c"], 0.834, delta=0.001)
        # A straight line through a convex Pi over dphi up to 0.05 is steeper than the limit slope.
        self.assertGreater(got["B_linear"], 0.45)

    def test_a_partly_jammed_level_does_not_enter(self):
        got = pressure_slope.slope_at_phi_c(convex_pressure(0.834, 0.4, 2.0, 0.0))
        self.assertEqual(got["levels"], 6)  # phi_c + 0.01 .. + 0.06; phi_c + 0.002 has an unjammed seed

    def test_a_linear_pressure_gives_the_same_B_both_ways(self):
        got = pressure_slope.slope_at_phi_c(convex_pressure(0.82, 0.5, 0.0, 0.0))
        self.assertAlmostEqual(got["B"], 0.5, delta=1e-6)
        self.assertAlmostEqual(got["B_linear"], 0.5, delta=1e-6)


def eq_u_profile(H, layer, slip, U=0.02):
    """Eq:u with the plates' velocity slip U: u = U (slip + (1 - slip)(1 - zeta^2)) in the layers."""
    z = [-H / 2 + 0.5 + k for k in range(int(H))]
    u = []
    for zi in z:
        zeta = (abs(zi) - H / 2 + layer) / layer
        u.append(U if zeta <= 0 else U * (slip + (1 - slip) * (1 - zeta * zeta)))
    return {"velocity_profile": {"z": z, "u": u}}


class Slip(unittest.TestCase):
    def test_no_slip_parabola_reads_below_the_rule_from_three_bins_up(self):
        # The linear extrapolation misses the parabola's curvature: 1/12 at a layer of 3 bins,
        # about 1/(3 l^2) wider; under the page's 0.1 either way.
        for layer, bound in ((3, 0.09), (8, 0.02), (25, 0.002)):
            got = pipeline.slip_summary(eq_u_profile(100, layer, 0.0))
            self.assertLess(abs(got["slip"]), bound, layer)
            self.assertGreater(got["u1_over_U_M"], 0.0)

    def test_a_sliding_plug_reads_its_slip(self):
        got = pipeline.slip_summary(eq_u_profile(100, 10, 0.9))
        self.assertAlmostEqual(got["slip"], 0.9, delta=0.02)
        self.assertAlmostEqual(got["U_M"], 0.02, delta=1e-12)

    def test_the_sheared_layer_is_counted_in_bins(self):
        got = pipeline.slip_summary(eq_u_profile(100, 20, 0.0))
        # u < 0.95 U where zeta^2 > 0.05: zeta > 0.224, i.e. the outer 15.5 of 20 bins.
        self.assertAlmostEqual(got["sheared_bins_per_side"], 16, delta=1)


if __name__ == "__main__":
    unittest.main()
