"""``usdemo demo -o DIR``: the whole pipeline on procedural samples, no data files needed.

Writes, in DIR: ``neutral_walk.usda``, ``tired_walk.usda``, ``neutral_run.usda`` (from
:mod:`usdemo.samples`), ``tired.emotion.usda`` (the component of tired walk vs. walk) and
``tired_run.usda`` (the run with that component added).
"""
from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from .. import api, samples
from ..atomic import sha256_file
from ..clip import ClipSource
from ..errors import UsdemoError
from ..provenance import component_summary
from ..emotion_transfer import DEFAULT_ESTIMATOR, check_intensity_for, check_params
from ..provenance import make_provenance
from .. import output_paths as paths_module
from .common import add_estimator_options, add_intensity_option, check_component_output, \
    estimator_record, intensity_of, params_of

SAMPLE_FILES = {"neutral_walk": "neutral_walk.usda", "tired_walk": "tired_walk.usda",
                "neutral_run": "neutral_run.usda"}
COMPONENT_FILE = "tired.emotion.usda"
RESULT_FILE = "tired_run.usda"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="write sample walks and runs and a transferred 'tired run' (no data needed)",
        description="Generate a neutral walk, a tired walk and a neutral run procedurally, extract "
                    "the 'tired' emotion component from the walks and add it to the run. Writes "
                    f"{', '.join(SAMPLE_FILES.values())}, {COMPONENT_FILE} and {RESULT_FILE} to DIR.")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory to write into")
    p.add_argument("--force", action="store_true",
                   help="replace files of those five names in DIR, whoever wrote them (without it, "
                        "only the ones an earlier 'usdemo demo' wrote are replaced)")
    add_intensity_option(p)
    add_estimator_options(p, joint_map=False)
    p.set_defaults(func=run)


def written_by_demo(path: Path) -> bool:
    """Whether ``path`` is a USD layer whose provenance says ``usdemo demo`` wrote it."""
    if not path.is_file():
        return False
    try:
        from ..usd.stage_util import layer_info
        command = str((layer_info(path).get("usdemo") or {}).get("command") or "")
        words = [w for w in shlex.split(command) if not w.startswith("-")]
    except (UsdemoError, ValueError, AttributeError):
        return False
    return len(words) >= 2 and Path(words[0]).name == "usdemo" and words[1] == "demo"


def run(args: argparse.Namespace) -> int:
    out_dir = Path(args.output)
    paths = {name: out_dir / f for name, f in SAMPLE_FILES.items()}
    comp_path = out_dir / COMPONENT_FILE
    result_path = out_dir / RESULT_FILE
    # refuse before writing anything (also a DIR that is a file or below one, or unwritable);
    # a file an earlier demo wrote is replaced (the command can be run twice), any other only
    # with --force
    created = not out_dir.exists()
    paths_module.output_dir(out_dir)
    replace = {p: args.force or written_by_demo(p) for p in (*paths.values(), comp_path, result_path)}
    for p in (*paths.values(), result_path):
        paths_module.output_file(p, force=replace[p], mkdir=True)  # DIR itself is what -o names
    check_component_output(comp_path, force=replace[comp_path], mkdir=True)
    intensity = intensity_of(args)
    params = params_of(args)
    estimator = args.estimator or DEFAULT_ESTIMATOR
    check_params(estimator, params)
    check_intensity_for(estimator, intensity)
    argv = getattr(args, "argv", None)

    clips = {name: make() for name, make in samples.SAMPLES.items()}
    if created:
        out_dir.mkdir(parents=True, exist_ok=True)
        print(f"created {out_dir}")
    for name, clip in clips.items():
        prov = make_provenance((), argv=argv, sample=name, gait=clip.metadata.get("gait"))
        api.write_clip(clip, paths[name], force=replace[paths[name]], provenance=prov)
        print(f"wrote {paths[name]}: {name.replace('_', ' ')}, {clip.n_frames} frames at {clip.fps:g} fps")
    shas = {name: sha256_file(p) for name, p in paths.items()}

    def sourced(name: str):
        # the component's sources are the files just written
        return clips[name].replace(source=ClipSource(path=str(paths[name]), format="usdskel", sha256=shas[name],
                                                     producer=clips[name].source.producer))

    component = api.extract(sourced("neutral_walk"), sourced("tired_walk"), estimator=estimator,
                            params=params)
    api.save_component(component, comp_path, force=replace[comp_path],
                       provenance={k: v for k, v in make_provenance((), argv=argv).items() if k != "sources"})
    print(f"wrote {comp_path}: {component.estimator} component of {len(component.joints)} joints, "
          f"frame ratio {component.frame_ratio:.4g}")

    result = api.apply(component, sourced("neutral_run"), intensity=intensity)
    prov = make_provenance(
        [{"path": str(paths[name]), "sha256": shas[name], "role": role}
         for name, role in (("neutral_walk", "neutral"), ("tired_walk", "emotional"), ("neutral_run", "target"))],
        argv=argv, estimator=estimator_record(component), params=dict(component.params),
        intensity=intensity, component=component_summary(component, path=comp_path))
    api.write_clip(result, result_path, force=replace[result_path], provenance=prov)
    print(f"wrote {result_path}: tired run ({component.estimator}, intensity {intensity:g}), "
          f"{result.n_frames} frames at {result.fps:g} fps")
    print(f"next: usdemo inspect {comp_path}   (or open {result_path} in usdview)")
    return 0
