"""Output folders are crash-safe: signals, SIGKILL, concurrent runs, foreign files, read-only and missing parents.

Three subprocess tests (a real ``cfpath plan`` killed by SIGTERM, killed by SIGKILL, and two runs on one ``--out``);
the rest in-process through ``cli.main``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cfpath
import cfpath.io.pipeline
from cfpath import cli
from cfpath.io import _output

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = (EXAMPLES / "paper_optimised.toml").read_text()
FAST = ("--no-figures", "--no-html", "--quiet")


def start(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cfpath.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_temporary(folder: Path, name: str, proc: subprocess.Popen, timeout: float = 120.0) -> Path:
    """The run's temporary folder, once it exists (the run is then planning, its signal handlers installed)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = list(folder.glob(f".{name}.cfpath-tmp-{proc.pid}"))
        if found:
            return found[0]
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the run never created its temporary folder")


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def scenario(tmp_path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(BASE)
    return path


def test_sigterm_removes_the_unfinished_output_and_the_missing_parents_stay_missing(tmp_path, scenario):
    proc = start("plan", str(scenario), "--out", "results/run", "--quiet", cwd=tmp_path)
    wait_for_temporary(tmp_path, "run", proc)  # staged in the nearest existing folder: results/ is not created
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines() == ["cfpath: interrupted (SIGTERM); the unfinished output was removed"]
    assert listing(tmp_path) == ["s.toml"]


def test_after_sigkill_the_next_run_removes_the_leftovers(tmp_path, scenario):
    proc = start("plan", str(scenario), "--out", "run", "--quiet", cwd=tmp_path)
    leftover = wait_for_temporary(tmp_path, "run", proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert leftover.is_dir()  # nothing can run on SIGKILL
    assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 0
    assert listing(tmp_path) == ["run", "s.toml"]
    assert (tmp_path / "run" / "report.json").is_file()


def test_two_runs_on_one_out_one_wins_the_other_says_so_and_leaves_nothing(tmp_path, scenario):
    first = start("plan", str(scenario), "--out", "run", *FAST, cwd=tmp_path)
    wait_for_temporary(tmp_path, "run", first)  # it holds the lock from before it creates its temporary folder
    first.send_signal(signal.SIGSTOP)  # frozen mid-run: the second run certainly meets it
    try:
        second = subprocess.run([sys.executable, "-m", "cfpath.cli", "plan", str(scenario), "--out", "run", "--quiet"],
                                cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    finally:
        first.send_signal(signal.SIGCONT)
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 2 and len(lines) == 1, second.stderr
    assert f"another cfpath run (pid {first.pid}) is writing it" in lines[0]
    assert sorted(p.name for p in tmp_path.glob(".run.*")) == sorted([f".run.cfpath-tmp-{first.pid}", first_lock(tmp_path)])
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert listing(tmp_path) == ["run", "s.toml"]
    assert (tmp_path / "run" / "report.json").is_file()


def first_lock(folder: Path) -> str:
    (lock,) = folder.glob(".run.*.cfpath-lock")
    return lock.name


# -- in-process ---------------------------------------------------------------------------------------------------


def test_sighup_and_sigint_inside_a_run_remove_everything(scenario, tmp_path, monkeypatch, capsys):
    real_run = cfpath.io.pipeline.run
    for sig in (signal.SIGHUP, signal.SIGINT):

        def interrupted(*args, _sig=sig, **kwargs):
            os.kill(os.getpid(), _sig)  # delivered at the next bytecode: mid-run
            time.sleep(5)
            return real_run(*args, **kwargs)

        monkeypatch.setattr(cfpath.io.pipeline, "run", interrupted)
        before = signal.getsignal(sig)
        assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 128 + sig
        assert capsys.readouterr().err.strip().splitlines() == [
            f"cfpath: interrupted ({signal.Signals(sig).name}); the unfinished output was removed"]
        assert listing(tmp_path) == ["s.toml"] and signal.getsignal(sig) is before


def test_a_refused_out_is_refused_before_planning_and_keeps_the_users_files(scenario, tmp_path, monkeypatch, capsys):
    def never(*args, **kwargs):
        raise AssertionError("planned although --out is refused")

    monkeypatch.setattr(cfpath.io.pipeline, "run", never)
    (tmp_path / "precious").mkdir()
    (tmp_path / "precious" / "notes.txt").write_text("keep me")
    cases = {"precious": "not written by cfpath", ".": "current folder", str(tmp_path): "current folder",
             str(tmp_path.parent): "current folder"}
    for out, message in cases.items():
        assert cli.main(["plan", str(scenario), "--out", out, "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("cfpath: error: --out") and message in err[0], err
    assert (tmp_path / "precious" / "notes.txt").read_text() == "keep me"
    assert listing(tmp_path) == ["precious", "s.toml"]


def test_an_old_output_is_replaced_only_while_it_holds_nothing_but_what_cfpath_wrote(scenario, tmp_path, capsys):
    assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 0
    manifest = json.loads((tmp_path / "run" / _output.MARKER).read_text())
    assert sorted(manifest["files"]) == ["report.json", "rollout.csv", "trajectory.csv"]
    assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 0  # an earlier output is replaced
    # an input kept inside the old output: refused (it would go with the folder), and kept
    (tmp_path / "run" / "copy.toml").write_text(BASE)
    (tmp_path / "run" / "part.stl").write_text("solid")
    (tmp_path / "run" / "mine").mkdir()  # an empty folder of the user's counts too
    for path in (tmp_path / "run" / "copy.toml", scenario):
        assert cli.main(["plan", str(path), "--out", "run", "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and ("holds the input" in err[0] or "holds files cfpath did not write" in err[0]), err
    assert (tmp_path / "run" / "copy.toml").read_text() == BASE and (tmp_path / "run" / "part.stl").is_file()
    (tmp_path / "run" / "copy.toml").unlink()
    (tmp_path / "run" / "part.stl").unlink()
    assert cli.main(["plan", str(scenario), "--out", "run", "--quiet"]) == 2
    assert "holds files cfpath did not write (mine/)" in capsys.readouterr().err
    assert (tmp_path / "run" / "mine").is_dir()
    assert listing(tmp_path) == ["run", "s.toml"]


def test_a_read_only_previous_output_is_refused_and_leaves_no_old_folder(scenario, tmp_path, monkeypatch, capsys):
    assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 0
    run = tmp_path / "run"
    real_access = os.access
    # as root a chmod does not stop anything: make the check see what a user sees on `chmod -R a-w run`
    monkeypatch.setattr(_output.os, "access", lambda p, mode: False if Path(p) == run else real_access(p, mode))
    assert cli.main(["plan", str(scenario), "--out", "run", *FAST]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "read-only" in err[0], err
    assert listing(tmp_path) == ["run", "s.toml"] and (run / "report.json").is_file()


def test_a_failed_run_creates_no_parent_folder(scenario, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.replace("center = [0.35, 0.25, 0.40]", "center = [0.58, 0.0, 0.32]"))  # touches the start
    assert cli.main(["plan", str(bad), "--out", "a/b/run", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cfpath: error: {bad}: start is"), err
    assert listing(tmp_path) == ["bad.toml", "s.toml"]
    assert cli.main(["plan", str(scenario), "--out", "a/b/run", *FAST]) == 0  # a successful one creates them
    assert (tmp_path / "a" / "b" / "run" / "report.json").is_file() and listing(tmp_path) == ["a", "bad.toml", "s.toml"]


def test_leftovers_are_removed_only_if_cfpath_made_them_and_their_process_is_gone(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()  # its pid is now free
    ours = tmp_path / f".run.cfpath-tmp-{dead.pid}"
    ours.mkdir()
    (ours / _output._TMP_MARKER).write_text("")
    alike = tmp_path / f".notes.cfpath-tmp-{dead.pid}"  # same name pattern, no marker: not ours
    alike.mkdir()
    alive = tmp_path / f".run.cfpath-tmp-{os.getppid()}"
    alive.mkdir()
    (alive / _output._TMP_MARKER).write_text("")
    assert _output.sweep_leftovers(tmp_path) == [ours]
    assert listing(tmp_path) == sorted([alike.name, alive.name])


def test_an_output_with_subfolders_written_by_cfpath_is_replaced(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with _output.OutputFolder(tmp_path / "demo") as tmp:  # what `cfpath demo` writes: one folder per run
        (tmp / "paper_fixed").mkdir()
        (tmp / "paper_fixed" / "report.json").write_text("{}")
        (tmp / "summary.txt").write_text("table")
    manifest = json.loads((tmp_path / "demo" / _output.MARKER).read_text())["files"]
    assert sorted(manifest) == ["paper_fixed/report.json", "summary.txt"]
    with _output.OutputFolder(tmp_path / "demo") as tmp:
        (tmp / "summary.txt").write_text("new")
    assert listing(tmp_path / "demo") == [_output.MARKER, "summary.txt"] and listing(tmp_path) == ["demo"]
