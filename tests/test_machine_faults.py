"""Faults of the machine and of what surrounds a run, on real processes, files and clusters: a full
disk (a small tmpfs in a private mount namespace), an FMU library that cannot load, a port that is
no Dask scheduler (a plain HTTP server), more workers than the machine holds, a paced tick longer
than anyone waits, a damaged store, and a campaign folder copied or made by another spec."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import zipfile
from http.server import HTTPServer, SimpleHTTPRequestHandler

import pyarrow.parquet as pq
import pytest

from fwmav.tools.campaign.store import Store
from fwmav.tools.cli import main
from fwmav.tools.experiments.run import run

SPEC = 'target = "robobee-hover"\nstop_time = 0.05\nruns = 2\n'


def write(path, text):
    path.write_text(text)
    return path


def terminate(command: subprocess.Popen, within: float) -> None:
    """SIGTERM to a command, which must end with exit code 143 (128 + SIGTERM) within `within` s."""
    command.send_signal(signal.SIGTERM)
    started = time.monotonic()
    _, stderr = command.communicate(timeout=30)
    assert command.returncode == 143 and time.monotonic() - started < within, stderr


def campaign_argv(spec, out, build_dir, *more):
    return ["campaign", str(spec), "--out", str(out), "--build", str(build_dir), *more]


# -- a full disk -------------------------------------------------------------------------------


def test_a_full_disk_ends_a_run_in_error_keeping_every_whole_row_and_refuses_one_before_time_0(small_disk, build_dir):
    fly = f'"$PY" -m fwmav.tools.cli run robobee-hover --stop-time 10 --out "$DISK/o" --build {build_dir}'
    disk = small_disk(f'{fly} > "$DISK/out.txt" 2> "$DISK/err.txt"; echo $? > "$DISK/rc"', "20m", "11M")
    assert (disk / "rc").read_text() == "1\n", (disk / "err.txt").read_text()
    summary = json.loads((disk / "o" / "summary.json").read_text())
    assert summary["status"] == "error", summary
    assert "No space left on device" in summary["reason"] and "o.partial/result.csv" in summary["reason"]
    lines = (disk / "o" / "result.csv").read_text().splitlines()
    assert len({line.count(",") for line in lines}) == 1  # no half line: the file ends at its last whole block
    assert float(lines[-1].split(",")[0]) == summary["end_time"] < 10
    assert sorted(p.name for p in disk.iterdir()) == ["err.txt", "o", "out.txt", "rc"]  # no .partial, no lock
    # a disk too full for the FMUs to be unpacked: refused before time 0, nothing left, the file named
    disk = small_disk(f'{fly} 2> "$DISK/err.txt"; echo $? > "$DISK/rc"', "20m", "18M")
    assert (disk / "rc").read_text() == "1\n"
    err = (disk / "err.txt").read_text()
    assert "No space left on device" in err and "/o.partial/.work/" in err, err
    assert sorted(p.name for p in disk.iterdir()) == ["err.txt", "rc"]


@pytest.mark.hosts("container")
@pytest.mark.parametrize("fill", ["13M", "9M"])  # full as the FMUs are checked, or as the container is built
def test_a_container_that_a_full_disk_cannot_hold_is_refused_leaving_nothing(small_disk, build_dir, fill):
    fly = '"$PY" -m fwmav.tools.cli run robobee-hover --stop-time 0.1 --host container --out "$DISK/o"'
    fly += f" --build {build_dir}"
    disk = small_disk(f'{fly} 2> "$DISK/err.txt"; echo $? > "$DISK/rc"', "20m", fill)
    err = (disk / "err.txt").read_text()
    assert (disk / "rc").read_text() == "1\n" and "No space left on device" in err and "/o.partial/.work/" in err, err
    assert sorted(p.name for p in disk.iterdir()) == ["err.txt", "rc"]


@pytest.mark.slow
def test_a_full_disk_is_no_runs_result_and_the_same_command_flies_them_again(small_disk, build_dir, tmp_path):
    spec = write(tmp_path / "full.toml", 'target = "robobee-hover"\nstop_time = 1.0\nruns = 6\n')
    fly = f'"$PY" -m fwmav.tools.cli campaign {spec} --out "$DISK/c" --build {build_dir} --keep all --workers 2'
    disk = small_disk(
        f'{fly} 2> "$DISK/err1.txt"; echo $? > "$DISK/rc1"; cp -a "$DISK/c" "$COPY/first"; '  # off the small disk
        f'rm "$DISK/filler"; {fly} > "$DISK/out2.txt" 2> "$DISK/err2.txt"; echo $? > "$DISK/rc2"',
        "40m",
        "22M",
    )
    assert (disk / "rc1").read_text() == "1\n"
    first = json.loads((disk / "first" / "summary.json").read_text())
    assert first["status"] == "error" and "No space left on device" in first["reason"], first
    assert "it is not recorded, and the same command flies it again" in first["reason"]
    assert "error" not in first["counts"]  # the machine's failure is no run's result
    assert "No space left on device" in (disk / "err1.txt").read_text()
    assert (disk / "rc2").read_text() == "0\n", (disk / "err2.txt").read_text()
    rows = pq.read_table(disk / "c" / "runs.parquet").to_pylist()
    assert [row["status"] for row in rows] == ["completed"] * 6
    assert sorted(p.name for p in (disk / "c" / "runs").iterdir()) == [str(i) for i in range(6)]
    assert not [p for p in (disk / "c").rglob("*.partial")] and not (disk / "c" / ".work").exists()


# -- an FMU whose library cannot load ---------------------------------------------------------


def not_elf(fmu, target, library):
    """The FMU with its Linux library replaced by text (as one whose dependency is missing fails)."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(target, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info, b"not an ELF file\n" if info.filename == library else zin.read(info))
    return target


def test_an_fmu_whose_library_cannot_load_is_refused_leaving_nothing_and_the_working_folder(
    build_dir, tmp_path, monkeypatch, capsys
):
    not_elf(build_dir / "examples" / "CascadedPID.fmu", tmp_path / "pid.fmu", "binaries/linux64/CascadedPID.so")
    monkeypatch.chdir(tmp_path)
    argv = ["run", "robobee-hover", "--stop-time", "0.1", "--build", str(build_dir), "--out", "o"]
    assert main([*argv, "--fmu", "controller=pid.fmu"]) == 1
    assert "component controller" in capsys.readouterr().err
    assert os.getcwd() == str(tmp_path)  # fmpy left it in the library's folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pid.fmu"]  # no o.partial, no .o.lock
    # a campaign of an archive with such an FMU is refused before any worker starts
    archive = tmp_path / "bad.ssp"
    with zipfile.ZipFile(build_dir / "ssp" / "robobee-hover.ssp") as zin, zipfile.ZipFile(archive, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "resources/Controller.fmu":
                data = not_elf(zin.open(info), tmp_path / "c.fmu", "binaries/linux64/Controller.so").read_bytes()
            zout.writestr(info, data)
    spec = write(tmp_path / "bad.toml", 'target = "bad.ssp"\nstop_time = 0.05\n')
    assert main(campaign_argv(spec, "c", build_dir)) == 1
    err = capsys.readouterr().err
    assert "component controller: " in err and "bad.ssp: member resources/Controller.fmu: cannot be loaded" in err
    assert not (tmp_path / "c").exists() and os.getcwd() == str(tmp_path)


QUITTER = '''
"""The cascaded PID, whose steps fail from 0.05 s on."""
import ctypes

import cascaded_pid


class Quitter(cascaded_pid.CascadedPID):
    def do_step(self, current_time, step_size):
        return current_time < 0.05 and super().do_step(current_time, step_size)


ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))  # pythonfmu 0.7.0 releases it per instance
'''


@pytest.mark.hosts("container")
def test_the_container_of_an_fmu_whose_step_fails_is_left_nowhere(build_dir, tmp_path, monkeypatch):
    from pythonfmu import FmuBuilder

    examples = os.path.join(os.path.dirname(__file__), "..", "fmus", "examples")
    monkeypatch.syspath_prepend(examples)
    script = write(tmp_path / "quitter.py", QUITTER)
    fmu = FmuBuilder.build_FMU(
        script, dest=tmp_path, project_files=[os.path.join(examples, "cascaded_pid.py")], needsExecutionTool=False
    )
    (tmp_path / "tmp").mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    monkeypatch.setattr("tempfile.tempdir", None)  # read $TMPDIR again
    summary, out = run(
        "robobee-hover", out=tmp_path / "o", build_dir=build_dir, stop_time=0.2, host="container",
        fmus={"controller": fmu},
    )  # fmt: skip
    assert summary["status"] == "error" and "an embedded FMU failed" in summary["reason"]
    assert list((tmp_path / "tmp").iterdir()) == []
    assert sorted(p.name for p in out.iterdir()) == ["flown.ssp", "result.csv", "summary.json"]


# -- schedulers that are not, and runaway workers ---------------------------------------------


@pytest.fixture
def web_server():
    """A plain HTTP server on a free loopback port (a dashboard, say): it takes the connection and
    waits for a request line."""
    server = HTTPServer(("127.0.0.1", 0), SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_a_port_that_is_no_dask_scheduler_is_refused_within_the_timeout(build_dir, tmp_path, web_server, capsys):
    spec = write(tmp_path / "s.toml", SPEC)
    started = time.monotonic()
    assert main(campaign_argv(spec, tmp_path / "out", build_dir, "--scheduler", web_server, "--timeout", "2")) == 1
    assert time.monotonic() - started < 10  # it waited for ever in Dask's Client
    assert f"--scheduler {web_server}: no Dask scheduler answered within 2 s" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_a_signal_ends_the_wait_for_a_scheduler_that_says_nothing(build_dir, tmp_path, web_server):
    spec = write(tmp_path / "s.toml", SPEC)
    argv = campaign_argv(spec, tmp_path / "out", build_dir, "--scheduler", web_server, "--timeout", "120")
    command = subprocess.Popen([sys.executable, "-m", "fwmav.tools.cli", *argv], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "out").exists() and time.monotonic() < deadline:  # made before it connects
        time.sleep(0.05)
    time.sleep(0.5)
    terminate(command, within=15)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["signal"] == "SIGTERM" and summary["flown_now"] == 0


@pytest.mark.slow
def test_more_workers_than_the_machine_holds_are_capped_and_said_so(build_dir, tmp_path, capsys):
    spec = write(tmp_path / "s.toml", SPEC)
    assert main(campaign_argv(spec, tmp_path / "out", build_dir, "--workers", "1000")) == 0
    cores = len(os.sched_getaffinity(0))
    assert f"fwmav: --workers 1000: this machine holds {cores} ({cores} cores" in capsys.readouterr().err
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["workers"] == cores


@pytest.mark.slow
def test_the_workers_start_with_sigint_blocked(build_dir, tmp_path):
    """A Ctrl-C while a worker's Python starts (before it ignores SIGINT) killed it with "Fatal Python
    error: init_import_site": multiprocessing's resource tracker, started in Dask's spawning thread,
    unblocked SIGINT there."""
    import psutil

    spec = write(tmp_path / "s.toml", SPEC)
    argv = campaign_argv(spec, tmp_path / "out", build_dir, "--workers", "2")
    command = subprocess.Popen([sys.executable, "-m", "fwmav.tools.cli", *argv], stderr=subprocess.PIPE, text=True)
    masks = {}
    while command.poll() is None:
        for child in psutil.Process(command.pid).children(recursive=True):
            try:
                if child.pid not in masks and "spawn_main" in " ".join(child.cmdline()):
                    status = open(f"/proc/{child.pid}/status").read()
                    masks[child.pid] = int(status.split("SigBlk:")[1].split()[0], 16)
            except (psutil.Error, OSError):
                pass  # it ended meanwhile
        time.sleep(0.01)
    assert command.wait() == 0, command.stderr.read()
    assert len(masks) >= 2 and all(mask & 1 << (signal.SIGINT - 1) for mask in masks.values()), masks


# -- a paced tick longer than anyone waits ----------------------------------------------------


def test_a_signal_ends_a_paced_runs_long_tick(build_dir, tmp_path):
    out = tmp_path / "o"
    argv = ["run", "robobee-hover", "--realtime", "--speed", "1e-6", "--stop-time", "0.01", "--out", str(out)]
    command = subprocess.Popen(
        [sys.executable, "-m", "fwmav.tools.cli", *argv, "--build", str(build_dir)], stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while not (tmp_path / "o.partial" / "result.csv").exists() and time.monotonic() < deadline:  # ticking: 500 s each
        time.sleep(0.05)
    time.sleep(0.3)
    terminate(command, within=10)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["end_time"] < 0.01


# -- what a command reads: specs, stores, folders ---------------------------------------------


def test_a_spec_that_is_no_file_is_refused_without_reading_it(build_dir, tmp_path, capsys):
    os.mkfifo(tmp_path / "pipe.toml")  # opened, it would wait for a writer
    for spec in ("/dev/zero", tmp_path / "pipe.toml"):  # /dev/zero: read until memory runs out
        assert main(campaign_argv(spec, tmp_path / "out", build_dir)) == 1
        assert f"fwmav: error: {spec}: not a file" in capsys.readouterr().err
    big = write(tmp_path / "big.toml", SPEC + "#" * (1 << 20))
    assert main(campaign_argv(big, tmp_path / "out", build_dir)) == 1
    assert f"{big}: larger than 1 MiB" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "damage, message",
    [
        ("UPDATE runs SET row = '{bad' WHERE id = 1", "runs.sqlite: run 1: its row is not JSON (Expecting property"),
        ("UPDATE runs SET row = '[1]' WHERE id = 0", "runs.sqlite: run 0: its row is not that run's"),
        ("DROP TABLE runs; CREATE TABLE runs (a, b)", "runs.sqlite: not a campaign store that can be read (no such"),
    ],
)
def test_a_damaged_store_is_named_with_its_run(build_dir, tmp_path, capsys, damage, message):
    spec, out = write(tmp_path / "s.toml", SPEC), tmp_path / "out"
    out.mkdir()
    store = Store(out / "runs.sqlite", SPEC, "0" * 64)
    for i in range(2):
        store.add({"id": i, "status": "completed"})
    store.close()
    db = sqlite3.connect(out / "runs.sqlite")
    db.executescript(damage)
    db.close()
    assert main(campaign_argv(spec, out, build_dir)) == 1
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in out.iterdir()) == ["runs.sqlite"]


def test_a_copied_campaign_folder_is_refused_for_another_spec_and_for_its_own(build_dir, tmp_path, capsys):
    copied = tmp_path / "c-copied"
    copied.mkdir()
    (copied / "campaign.toml").write_text(SPEC)
    (copied / "runs.parquet").write_bytes(b"PAR1")
    (copied / "summary.json").write_text("{}")
    other = write(tmp_path / "other.toml", SPEC.replace("runs = 2", "runs = 3"))
    assert main(campaign_argv(other, copied, build_dir)) == 1
    assert f"{copied}: holds the runs of another spec ({copied}/campaign.toml is not" in capsys.readouterr().err
    same = write(tmp_path / "same.toml", SPEC)
    assert main(campaign_argv(same, copied, build_dir)) == 1
    assert "holds a campaign's runs.parquet without its store runs.sqlite" in capsys.readouterr().err
    assert sorted(p.name for p in copied.iterdir()) == ["campaign.toml", "runs.parquet", "summary.json"]
    assert (copied / "runs.parquet").read_bytes() == b"PAR1"
    endless = tmp_path / "endless"  # its campaign.toml was read whole: for ever
    endless.mkdir()
    (endless / "campaign.toml").symlink_to("/dev/zero")
    assert main(campaign_argv(same, endless, build_dir)) == 1
    assert f"{endless}/campaign.toml: not a file" in capsys.readouterr().err
