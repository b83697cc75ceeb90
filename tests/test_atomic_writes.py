"""Every write is atomic and symlink-safe: planted links, SIGTERM mid-write, concurrent writers.

Also the tiny trials (2–8 samples) that once could not be written with their reconstruction.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import strapdown as sd
from strapdown.io.atomic import atomic_output
from strapdown.io.mcap import read_mcap, write_mcap
from strapdown.trial import InputError

from conftest import wait_until


def _trial(n: int, rate: float = 100.0, gz: float = 9.80665) -> sd.Trial:
    t = np.arange(n) / rate
    return sd.Trial(t, np.tile([0.0, 0.0, gz], (n, 1)), gyro=np.tile([0.1, -0.2, 0.3], (n, 1)))


def _temp_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_planted_symlinks_at_every_predictable_temp_name_are_not_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out.mcap"
    # The names earlier versions used (fixed, or with our pid) and a few more a user could guess.
    names = [f"{out.name}.tmp", f".{out.name}.tmp", f".{out.name}.{os.getpid()}.tmp", f"{out.name}.partial",
             f".{out.name}.partial", f"{out.name}~"]
    for n in names:
        (tmp_path / n).symlink_to(victim)
    write_mcap(out, _trial(50))
    assert victim.read_text() == "precious"
    assert all((tmp_path / n).is_symlink() for n in names)
    assert read_mcap(out).trial.n == 50


def test_writing_over_a_symlink_replaces_the_link_not_its_target(tmp_path):
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"keep")
    out = tmp_path / "out.mcap"
    out.symlink_to(victim)
    write_mcap(out, _trial(20))
    assert victim.read_bytes() == b"keep" and not out.is_symlink() and read_mcap(out).trial.n == 20


def test_existing_permissions_are_kept_and_new_files_follow_the_umask(tmp_path):
    out = tmp_path / "p.mcap"
    out.write_bytes(b"old")
    os.chmod(out, 0o640)
    write_mcap(out, _trial(10))
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    mask = os.umask(0o027)
    try:
        fresh = write_mcap(tmp_path / "new.mcap", _trial(10))
    finally:
        os.umask(mask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o640  # 0o666 & ~0o027


def test_a_failed_write_leaves_the_previous_file_and_no_temp_file(tmp_path):
    out = tmp_path / "f.txt"
    out.write_text("previous")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_output(out, "w") as (_, f):
            f.write("half")
            raise RuntimeError("boom")
    assert out.read_text() == "previous" and _temp_files(tmp_path) == []


def test_output_folder_problems_are_input_errors_before_any_work(tmp_path):
    with pytest.raises(InputError, match=r"output folder '.*nope' does not exist"):
        write_mcap(tmp_path / "nope" / "x.mcap", _trial(5))
    with pytest.raises(InputError, match="is a folder, not a file"):
        write_mcap(tmp_path, _trial(5))


_WRITER = """
import sys, numpy as np, strapdown as sd
from strapdown.io.mcap import write_mcap
n = int(sys.argv[2])
t = np.arange(n) / 1000.0
rng = np.random.default_rng(0)
tr = sd.Trial(t, rng.normal(size=(n, 3)), gyro=rng.normal(size=(n, 3)), angular_accel=rng.normal(size=(n, 3)))
print("ready", flush=True)
write_mcap(sys.argv[1], tr, progress=False, chunk_bytes=1 << 20)
print("done", flush=True)
"""


def test_sigterm_during_a_large_mcap_write_leaves_no_temp_file_and_the_old_file_intact(tmp_path):
    out = tmp_path / "big.mcap"
    write_mcap(out, _trial(30))
    before = out.read_bytes()
    env = dict(os.environ, PYTHONPATH=str(Path(sd.__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(out), "3000000"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        # Observable state: the temporary file exists and is growing.
        wait_until(lambda: any((tmp_path / n).stat().st_size > 1 << 20 for n in _temp_files(tmp_path)),
                   timeout=60, what="the temporary MCAP file to grow past 1 MiB")
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGTERM, proc.stderr.read()
    assert _temp_files(tmp_path) == []
    assert out.read_bytes() == before


def test_two_concurrent_writes_end_with_one_complete_readable_file(tmp_path):
    out = tmp_path / "same.mcap"
    trials = [_trial(20_000, gz=9.0), _trial(20_000, gz=10.0)]
    errors: list[BaseException] = []
    start = threading.Barrier(2)

    def write(tr):
        try:
            start.wait()
            write_mcap(out, tr, chunk_bytes=50_000)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(tr,)) for tr in trials]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    back = read_mcap(out).trial
    assert any(np.array_equal(back.accel, tr.accel) for tr in trials)  # one of them, whole, never a mixture
    assert _temp_files(tmp_path) == []


@pytest.mark.parametrize("n", [2, 3, 5, 8, 9])
def test_tiny_trials_write_with_their_reconstruction_and_read_back(tmp_path, n):
    tr = _trial(n)
    rec = sd.reconstruct(tr)
    p = write_mcap(tmp_path / f"t{n}.mcap", tr, rec)
    back = read_mcap(p)
    assert back.trial.n == n and np.array_equal(back.trial.time, tr.time)
    for k in ("position", "velocity", "quaternion", "euler"):
        assert np.array_equal(back.derived[k], rec.euler("ZYX") if k == "euler" else getattr(rec, k)), k
    # The path message decodes with the ROS 2 decoder: n poses, the reconstructed positions.
    with open(p, "rb") as f:
        msgs = [m for _, _, _, m in make_reader(f, decoder_factories=[DecoderFactory()])
                .iter_decoded_messages(topics=["/body/path"])]
    assert len(msgs) == 1 and len(msgs[0].poses) == n
    got = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in msgs[0].poses])
    assert np.array_equal(got, rec.position)
    assert [q.header.frame_id for q in msgs[0].poses] == ["world"] * n
