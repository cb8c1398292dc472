"""The command line: light imports for --help, clean errors, exit codes."""
import subprocess
import sys
import pytest


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hops_graph.cli", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_help_lists_commands_without_heavy_imports():
    code = ("import sys; from hops_graph import cli; cli.build_parser().format_help(); "
            "heavy = [m for m in ('numpy', 'gtsam', 'open3d', 'trimesh', 'scipy') if m in sys.modules]; "
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"--help imports heavy modules: {out.stdout}"
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("validate", "simulate", "demo"):
        assert cmd in r.stdout


def test_validate_missing_folder_is_one_line_error(tmp_path):
    r = run("validate", str(tmp_path / "nothing"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr + r.stdout
    assert "nothing" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_bad_set_option_is_one_line_error(tmp_path):
    r = run("simulate", "--scenario", "drag-chair", "--out", str(tmp_path / "x"), "--set", "nope=1")
    assert r.returncode == 2
    assert "unknown config key 'nope'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()


def test_no_command_prints_help():
    r = run()
    assert r.returncode == 2 and "COMMAND" in r.stdout


@pytest.mark.slow
def test_demo_simulates_validates_and_solves(tmp_path):
    r = run("demo", "--out", str(tmp_path / "demo"), "--solvers", "hps-vol")
    assert r.returncode == 0, r.stderr
    assert "passes validation" in r.stdout and "hps-vol" in r.stdout
    assert (tmp_path / "demo" / "capture" / "meta.json").exists()
    assert (tmp_path / "demo" / "hps-vol" / "metrics.json").exists()
