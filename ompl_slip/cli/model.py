"""``ompl-slip model``: evaluate slip ratio, slip angle and both risks for one state.

Evaluate the slip model (Eqs. 3-4) and the CVaR risk model (Eqs. 11-13) for one slope, heading,
speed and mass, and say whether it is traversable.
"""

from __future__ import annotations

import argparse
import math

from ompl_slip.cli.common import Command, add_model_args, add_output_args, add_wheel_radius_arg, print_json


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--slope", type=float, required=True, metavar="DEG",
                   help="signed slope [deg], positive when the direction of travel climbs")
    p.add_argument("--heading", type=float, required=True, metavar="DEG",
                   help="heading relative to the fall line [deg], 0..90")
    speed = p.add_mutually_exclusive_group(required=True)
    speed.add_argument("--speed", type=float, metavar="M/S",
                       help="linear velocity command [m/s] (omega = speed / wheel radius)")
    speed.add_argument("--omega", type=float, metavar="RAD/S", help="wheel angular speed [rad/s]")
    add_model_args(p, propagator=False, mass_required=True)
    add_wheel_radius_arg(p, "for --speed")
    add_output_args(p)


def run(args: argparse.Namespace) -> int:
    from ompl_slip.models.dataset import DEFAULT_WHEEL_RADIUS
    from ompl_slip.errors import ParameterError
    from ompl_slip.models.risk import DEFAULT_ALPHA, RiskModel
    from ompl_slip.models.slip_model import SlipModel
    from ompl_slip.validation import check_finite, check_nonnegative, check_positive

    model = SlipModel.load(args.slip_model) if args.slip_model else SlipModel()
    alpha = DEFAULT_ALPHA if args.alpha is None else check_finite("--alpha", args.alpha)
    if not 0.0 < alpha < 1.0:
        raise ParameterError(f"--alpha must lie in the open interval (0, 1), got {args.alpha!r}")
    risk = RiskModel(alpha=alpha)
    radius = check_positive("--wheel-radius", DEFAULT_WHEEL_RADIUS if args.wheel_radius is None
                            else args.wheel_radius, "m")
    # The options, named as the user typed them (the model's own errors say slope/omega/mass).
    limit = math.degrees(model.max_slope)
    slope = check_finite("--slope", args.slope, "deg")
    if abs(slope) > limit:
        raise ParameterError(f"--slope {slope:g} deg is outside the model's domain |slope| <= {limit:.4g} deg")
    heading = check_finite("--heading", args.heading, "deg")
    if not 0.0 <= heading <= 90.0:
        raise ParameterError(f"--heading must lie in [0, 90] deg (relative to the fall line), got {heading:g}")
    if args.omega is not None:
        omega = check_nonnegative("--omega", args.omega, "rad/s")
    else:
        omega = check_nonnegative("--speed", args.speed, "m/s") / radius
    model.check_mass(check_positive("--mass", args.mass, "kg"), "--mass")
    s, beta = model.slip(math.radians(slope), math.radians(heading), omega, args.mass)
    rho_s, rho_b = risk.risks(s, beta)
    traversable = risk.traversable(s, beta)
    if args.json:
        print_json({
            "slope_deg": args.slope, "heading_deg": args.heading, "omega_radps": omega,
            "mass_kg": args.mass, "alpha": risk.alpha, "slip_ratio": s, "slip_angle_rad": beta,
            "rho_slip_ratio": rho_s, "rho_slip_angle": rho_b, "traversable": traversable,
            "slip_model": str(args.slip_model) if args.slip_model else None,
        })
        return 0
    speed = f" ({args.speed:g} m/s)" if args.speed is not None else ""
    print(f"slope {args.slope:g} deg, heading {args.heading:g} deg, omega {omega:.4g} rad/s{speed}, "
          f"mass {args.mass:g} kg")
    print(f"slip ratio s      = {s:.6g}")
    print(f"slip angle beta   = {beta:.6g} rad ({math.degrees(beta):.4g} deg)")
    print(f"rho(R_s)          = {rho_s:.6g}   (CVaR, alpha = {risk.alpha:g})")
    print(f"rho(R_beta)       = {rho_b:.6g}")
    print(f"traversable       = {'yes' if traversable else 'no'}")
    return 0


COMMAND = Command.of(__doc__, configure, run)
