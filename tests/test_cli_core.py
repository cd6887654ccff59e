"""The command frame: exit codes, one-line errors, --debug tracebacks, closed pipes."""
from __future__ import annotations

import subprocess
import sys

from usdemo import __version__
from usdemo.cli import main


def test_version_and_usage(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert __version__ in capsys.readouterr().out
    try:
        main(["no-such-command"])
    except SystemExit as exc:
        assert exc.code == 2


def test_error_is_one_line_and_exit_1(tmp_path, capsys):
    rc = main(["convert", str(tmp_path / "missing.bvh"), "-o", str(tmp_path / "out.usda")])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.startswith("usdemo: error: ") and "missing.bvh" in err and "Traceback" not in err
    assert not (tmp_path / "out.usda").exists()


def test_debug_shows_traceback(tmp_path, capsys):
    rc = main(["--debug", "convert", str(tmp_path / "missing.bvh"), "-o", str(tmp_path / "o.usda")])
    assert rc == 1
    assert "Traceback" in capsys.readouterr().err


def test_closed_pipe_is_quiet():
    cmd = f"{sys.executable} -m usdemo plugins --json | head -c 10"
    proc = subprocess.run(["bash", "-c", cmd + "; exit ${PIPESTATUS[0]}"], capture_output=True, text=True)
    assert "Traceback" not in proc.stderr
    assert proc.returncode in (0, 141)  # 0 when the output fit in the pipe before head closed it


def test_building_the_plugin_host_stays_light():
    """Every command builds the host; heavy modules load only when an estimator or file needs them."""
    code = ("import sys; from usdemo.plugins import get_host; get_host(); "
            "heavy = [m for m in ('pxr', 'matplotlib', 'scipy.ndimage', 'scipy.linalg', 'scipy.optimize', "
            "'scipy.signal', 'scipy.spatial.distance', 'dask') if m in sys.modules]; print(heavy)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def test_sigterm_leaves_no_temporary_file_and_exits_143(tmp_path):
    """A farm's job killer sends SIGTERM: the half-written output must go, as on Ctrl-C."""
    import signal
    code = ("import sys, time, usdemo.cli.convert as c\n"
            "def slow(args):\n"
            "    from usdemo.atomic import atomic_output\n"
            "    with atomic_output(args.output) as tmp:\n"
            "        tmp.write_text('half')\n"
            "        print('writing', flush=True)\n"
            "        time.sleep(30)\n"
            "    return 0\n"
            "c.run = slow\n"
            "from usdemo.cli import main\n"
            "sys.exit(main(['convert', sys.argv[1], '-o', sys.argv[2]]))\n")
    src = tmp_path / "in.bvh"
    src.write_text("x")
    proc = subprocess.Popen([sys.executable, "-c", code, str(src), str(tmp_path / "out.usda")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.bvh"]
