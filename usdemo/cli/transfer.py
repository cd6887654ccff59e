"""``usdemo transfer --neutral B --emotional E TARGET -o OUT``: extract and apply in one go."""
from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from .. import api
from ..atomic import atomic_output, sha256_file
from ..component.file import export_component
from ..provenance import component_summary
from ..emotion_transfer import DEFAULT_ESTIMATOR, check_intensity_for, check_params
from ..errors import OutputError, UsdemoError
from ..postprocess import provenance as postprocess_provenance
from ..postprocess import resolve_chain
from ..provenance import make_provenance
from . import common
from .apply import add_min_match_option
from .common import add_estimator_options, add_intensity_option, check_clip_output_name, \
    check_component_output, estimator_record, intensity_of, joint_map_of, params_of, read_clip_input


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "transfer", help="extract an emotion from a neutral/emotional pair and add it to a motion",
        description="Extract the emotion component of EMOTIONAL relative to NEUTRAL and add it to "
                    "TARGET (e.g. walk + tired walk + run -> tired run), written as a UsdSkel layer. "
                    "Inputs may be BVH or USD in any mix.")
    p.add_argument("--neutral", required=True, metavar="B", help="the neutral (basic) motion")
    p.add_argument("--emotional", required=True, metavar="E", help="the same action with the emotion")
    p.add_argument("target", metavar="TARGET", help="the motion to give the emotion")
    add_intensity_option(p)
    add_min_match_option(p)
    common.add_feet_options(p)
    add_estimator_options(p)
    common.add_carry_option(p)
    p.add_argument("--component-out", metavar="FILE",
                   help="also write the component (*.emotion.usda); the output then records its "
                        "path and SHA-256 instead of the per-joint values")
    common.add_read_options(p)
    common.add_write_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    inputs = [args.neutral, args.emotional, args.target]
    if args.carry and args.estimator not in (None, "relation-aware"):
        raise UsdemoError(f"--carry maps the parts of the relation-aware estimator's component; drop "
                          f"--estimator {args.estimator} or use --estimator relation-aware")
    estimator = "relation-aware" if args.carry else args.estimator or DEFAULT_ESTIMATOR
    check_clip_output_name(args.output, " (the component goes to --component-out)")
    out = common.check_output(args, inputs=inputs, over_asset=args.target)
    comp_out = None
    if args.component_out:
        comp_out = check_component_output(args.component_out, inputs=inputs, force=args.force,
                                          mkdir=args.mkdir)
        if Path(comp_out).resolve() == Path(out).resolve():
            raise OutputError("--component-out and -o name the same file")
    intensity = intensity_of(args)
    params = params_of(args)
    check_params(estimator, params)  # fail before reading the inputs
    check_intensity_for(estimator, intensity)
    feet, post = common.feet_of(args), common.post_of(args)
    resolve_chain(feet, post)
    jm = joint_map_of(args)
    carry = common.carry_of(args)
    neutral = read_clip_input(args, args.neutral, "neutral")
    emotional = read_clip_input(args, args.emotional, "emotional")
    target = read_clip_input(args, args.target, "target")
    if carry is None:
        result, component = api.transfer(neutral, emotional, target, estimator=estimator, params=params,
                                         intensity=intensity, joint_map=jm, min_match=args.min_match,
                                         feet=feet, post=post)
    else:
        from ..carry.transfer import transfer as carry_transfer
        result, component, decision = carry_transfer(neutral, emotional, target, carry, params=params,
                                                     intensity=intensity, joint_map=jm, min_match=args.min_match,
                                                     feet=feet, post=post)
        print(decision.message)
    with contextlib.ExitStack() as commit:
        # the component and the layer are committed together: if writing the layer fails, the
        # component file is left as it was
        if comp_out is not None:
            prov = make_provenance((), argv=getattr(args, "argv", None))
            prov.pop("sources", None)
            tmp = commit.enter_context(atomic_output(comp_out, inputs=inputs, force=args.force))
            export_component(component, tmp, prov)
            summary = component_summary(component, path=comp_out, sha256=sha256_file(tmp))
        else:
            summary = component_summary(component, include_values=True)
        common.write_output(
            args, result, out,
            inputs=[(args.neutral, "neutral"), (args.emotional, "emotional"), (args.target, "target")]
            + ([(args.carry, "carry")] if carry is not None else []),
            over_asset=args.target,
            provenance_extra={"estimator": estimator_record(component), "params": dict(component.params),
                              "intensity": intensity, "component": summary,
                              "applied": common.estimator_report(result), **postprocess_provenance(result, feet)})
    common.print_estimator_report(common.estimator_report(result))
    if comp_out is not None:
        print(f"wrote {comp_out}: {component.estimator} component of {len(component.joints)} joints")
    print(common.wrote_line(args, result, out, target=target,
                            details=f"{component.estimator}, intensity {intensity:g}"))
    return 0
