"""Smoke test of an installed proprio_safe (a wheel or an sdist install), run from an empty folder.

Checks what a new user does first: ``proprio-safe --version`` (with the core's build), ``scene
list``, a 3 s ``walk`` that writes its JSON and does not fall, and ``go1 emulate`` answering one
LowCmd over UDP on loopback. Exits non-zero with the failing step named. Used by .ci/run and by
the release workflow (.github/workflows/wheels.yml) on every platform.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path


def run(*args: str) -> str:
    exe = shutil.which("proprio-safe")
    if exe is None:
        sys.exit("smoke: proprio-safe is not on PATH")
    print("+ proprio-safe", " ".join(args), flush=True)
    done = subprocess.run([exe, *args], capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        sys.exit(f"smoke: 'proprio-safe {' '.join(args)}' exited {done.returncode}\n"
                 f"{done.stdout}\n{done.stderr}")
    return done.stdout


def check_version() -> None:
    import proprio_safe

    text = " ".join(run("--version").split())  # argparse wraps long version lines
    print(text)
    if proprio_safe.__version__ not in text or "features: python" not in text:
        sys.exit(f"smoke: --version {text!r} lacks the version or the core build")


def check_walk() -> None:
    run("scene", "list")
    run("walk", "--scene", "flat", "--command", "0.3,0,0", "--seconds", "3",
        "--json", "walk.json")
    result = json.loads(Path("walk.json").read_text())
    print(f"walk: fell {result['fell']}, mean velocity {result['mean_velocity']}")
    if result["fell"]:
        sys.exit("smoke: the 3 s walk fell")


def check_emulator() -> None:
    from proprio_safe.go1.link.connection import Go1Connection
    from proprio_safe.lowlevel import MotorCommand

    exe = shutil.which("proprio-safe")
    assert exe is not None
    print("+ proprio-safe go1 emulate --lockstep --port 0 --seconds 60", flush=True)
    emulator = subprocess.Popen(
        [exe, "go1", "emulate", "--lockstep", "--port", "0", "--host", "127.0.0.1",
         "--seconds", "60"],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        assert emulator.stdout is not None
        banner = emulator.stdout.readline().strip()  # printed once the socket is bound
        print(banner)
        port = int(banner.split("udp://", 1)[1].split()[0].rsplit(":", 1)[1])
        with Go1Connection("127.0.0.1", port, 0, local_ip="127.0.0.1") as conn:
            deadline = time.monotonic() + 10.0
            state = None
            while state is None and time.monotonic() < deadline:
                conn.send(MotorCommand.damping(1.0))
                time.sleep(0.05)
                state = conn.recv_latest()
        if state is None:
            sys.exit("smoke: the emulator answered no LowCmd within 10 s")
        print(f"emulator answered: LowState with q[0..3] = {state.q[:3]}")
    finally:
        emulator.terminate()
        emulator.wait(timeout=30)


def main() -> None:
    check_version()
    check_walk()
    check_emulator()
    print("wheel smoke test passed")


if __name__ == "__main__":
    main()
