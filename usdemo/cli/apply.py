"""``usdemo apply COMPONENT TARGET -o OUT``: add an emotion component to a motion."""
from __future__ import annotations

import argparse

from .. import api
from ..joint_map import DEFAULT_MIN_MATCH
from ..provenance import component_summary
from ..emotion_transfer import check_intensity_for, effective_params
from ..postprocess import provenance as postprocess_provenance
from ..postprocess import resolve_chain
from . import common
from .common import add_estimator_options, add_intensity_option, check_clip_output_name, estimator_record, \
    intensity_of, joint_map_of, params_of, read_clip_input


def _share(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a share from 0 to 1, got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a share from 0 to 1, got {text!r}")
    return value


def add_min_match_option(p: argparse.ArgumentParser) -> None:
    """--min-match S: the share of the target's animated joints that must get a component."""
    p.add_argument("--min-match", metavar="S", type=_share, default=DEFAULT_MIN_MATCH,
                   help="refuse (exit 1, listing the unmatched joints) when fewer than this share of "
                        f"the target's animated joints match a joint of the component (default "
                        f"{DEFAULT_MIN_MATCH:g}; 0 applies to whatever matched)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "apply", help="add an emotion component to a motion",
        description="Add the emotion component in COMPONENT (from 'usdemo extract') to TARGET and "
                    "write the result as a UsdSkel layer. The estimator is the one that made the "
                    "component; its parameters are the component's unless --param overrides them.")
    p.add_argument("component", metavar="COMPONENT", help="emotion component file (*.emotion.usda)")
    p.add_argument("target", metavar="TARGET", help="the motion to give the emotion (BVH or USD)")
    add_intensity_option(p)
    add_min_match_option(p)
    common.add_feet_options(p)
    add_estimator_options(p, estimator_help="must match the component's estimator if given "
                                            "(apply always uses the component's own)")
    common.add_carry_option(p)
    common.add_read_options(p)
    common.add_write_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_clip_output_name(args.output, "")
    out = common.check_output(args, inputs=[args.component, args.target], over_asset=args.target)
    intensity = intensity_of(args)
    params = params_of(args)
    jm = joint_map_of(args)
    feet, post = common.feet_of(args), common.post_of(args)
    resolve_chain(feet, post)  # fail before reading the inputs
    component = api.load_component(args.component)
    merged = effective_params(component, params, estimator=args.estimator, path=args.component)
    check_intensity_for(component.estimator, intensity)  # before the target is read
    carry = common.carry_of(args)
    target = read_clip_input(args, args.target, "target")
    if carry is None:
        result = api.apply(component, target, intensity=intensity, params=params, joint_map=jm,
                           estimator=args.estimator, min_match=args.min_match, feet=feet, post=post)
    else:
        from ..carry.transfer import apply as carry_apply
        result, decision = carry_apply(component, target, carry, intensity=intensity, params=params,
                                       joint_map=jm, estimator=args.estimator, min_match=args.min_match,
                                       feet=feet, post=post)
        print(decision.message)
    common.write_output(
        args, result, out, inputs=[(args.component, "component"), (args.target, "target")]
        + ([(args.carry, "carry")] if carry is not None else []),
        over_asset=args.target,
        provenance_extra={"estimator": estimator_record(component), "params": merged,
                          "intensity": intensity,
                          "component": component_summary(component, path=args.component),
                          "applied": common.estimator_report(result), **postprocess_provenance(result, feet)})
    common.print_estimator_report(common.estimator_report(result))
    print(common.wrote_line(args, result, out, target=target,
                            details=f"{component.estimator}, intensity {intensity:g}"))
    return 0
