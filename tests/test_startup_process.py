"""The command line's process (models/_startup.py): the garbage collector paused while it starts and resumed
at the first plan or the first compilation; the end without tear-down keeps every output and clean-up."""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _python(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO), SYNCHRON_COMPILE_NOTICE="0")
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=300)


def test_end_process_runs_the_exit_handlers_and_keeps_buffered_output():
    r = _python("import atexit, sys, tempfile, os\n"
                "from models._startup import end_process\n"
                "d = tempfile.TemporaryDirectory()\n"  # its finalizer removes it at exit
                "print(d.name, file=sys.stderr)\n"
                "atexit.register(lambda: print('handler ran'))\n"
                "sys.stdout.write('x' * 100000 + '\\n')\n"
                "end_process(3)\n")
    assert r.returncode == 3
    assert r.stdout == "x" * 100000 + "\nhandler ran\n"
    assert not Path(r.stderr.strip()).exists()


def test_end_process_waits_for_a_running_thread():
    r = _python("import threading, time\n"
                "from models._startup import end_process\n"
                "threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start()\n"
                "end_process(4)\n")
    assert r.returncode == 4 and r.stdout == "thread done\n"


def test_collection_resumes_frozen_after_the_start_up():
    r = _python("import gc\n"
                "from models._startup import pause_collection, resume_collection, collection_paused\n"
                "pause_collection()\n"
                "a = (gc.isenabled(), collection_paused())\n"
                "resume_collection()\n"
                "print(a, gc.isenabled(), collection_paused(), gc.get_freeze_count() > 1000)\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "(False, True) True False True"


def test_collection_resumes_at_the_first_compilation():
    r = _python("import gc\n"
                "from models._startup import pause_collection\n"
                "from mission.compile_notice import start_watching\n"
                "pause_collection()\n"
                "start_watching()\n"
                "from numba import njit\n"
                "before = gc.isenabled()\n"
                "njit(lambda x: x + 1)(1)\n"  # not cached: a real compilation
                "print(before, gc.isenabled())\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False True"
