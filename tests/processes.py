"""Process helpers for the tests that kill a background command and check that its workers end with
it (Linux /proc)."""
import os
import signal
import subprocess
import time


def children(pid: int) -> list[int]:
    kids = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as f:
            kids += [int(x) for x in f.read().split()]
    return kids


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as f:
            return "\nState:\tZ" not in f.read()
    except FileNotFoundError:
        return False


def start_in_background(cmd: list[str]) -> subprocess.Popen:
    """Start ``cmd`` as a shell starts ``cmd &``: with SIGINT ignored."""
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))


def stop_and_wait(proc: subprocess.Popen, sig: int, timeout: float = 30) -> tuple[str, str, list[int]]:
    """Send ``sig`` to ``proc``, wait for it to exit and (up to 10 s) for its worker processes to end;
    returns its stdout, stderr and the workers it had when signalled."""
    workers = children(proc.pid)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    wait_until(lambda: not any(alive(w) for w in workers), 10)
    return out, err, workers


def wait_until(condition, timeout: float, step: float = 0.1) -> bool:
    """Poll ``condition()`` until it holds or ``timeout`` seconds pass; returns its last value."""
    deadline = time.time() + timeout
    while not condition() and time.time() < deadline:
        time.sleep(step)
    return bool(condition())
