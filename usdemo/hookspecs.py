"""Hook specifications: what a usdemo plugin may implement.

A plugin is a module or object with functions marked ``@usdemo.hookimpl``, registered through
the ``usdemo`` entry-point group (distributions are named ``usdemo-<name>``). Every hook returns
an iterable of records (:mod:`usdemo.records`); the host collects them from all plugins,
validates them and selects by name or file extension.

Example, a complete reader plugin::

    import usdemo
    from usdemo.records import ReaderSpec

    def read_npz(path, options):
        ...  # build and return a usdemo.Clip

    @usdemo.hookimpl
    def usdemo_readers():
        return [ReaderSpec(name="npz", extensions=(".npz",), read=read_npz,
                           description="numpy archives of joint rotations")]

and in the plugin's pyproject.toml::

    [project.entry-points.usdemo]
    npz = "usdemo_npz"
"""
from __future__ import annotations

from collections.abc import Iterable

import pluggy

from .records import EstimatorSpec, PostProcessSpec, ReaderSpec, WriterSpec

PROJECT = "usdemo"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def usdemo_readers() -> Iterable[ReaderSpec]:
    """Return the readers this plugin provides.

    Example::

        @usdemo.hookimpl
        def usdemo_readers():
            return [ReaderSpec("npz", (".npz",), read_npz)]
    """


@hookspec
def usdemo_writers() -> Iterable[WriterSpec]:
    """Return the writers this plugin provides.

    Example::

        @usdemo.hookimpl
        def usdemo_writers():
            return [WriterSpec("npz", (".npz",), write_npz)]
    """


@hookspec
def usdemo_estimators() -> Iterable[EstimatorSpec]:
    """Return the emotion-component estimators this plugin provides.

    Example::

        @usdemo.hookimpl
        def usdemo_estimators():
            return [EstimatorSpec("scale-all", "scales every rotation", estimate, apply)]
    """


@hookspec
def usdemo_postprocesses() -> Iterable[PostProcessSpec]:
    """Return the post-processes this plugin provides: passes the host runs on an estimator's
    output after ``apply`` (the built-in ``feet`` plants the feet; others run when named,
    ``--post NAME``).

    Example::

        @usdemo.hookimpl
        def usdemo_postprocesses():
            return [PostProcessSpec("hold-root", "keeps the root's path", run=hold_root)]

    where ``hold_root(target, output, params) -> Clip``.
    """
