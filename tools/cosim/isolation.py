"""A flight in a forked process of its own, for an archive that holds an FMU that is not ours.

Native code that crashes (a SIGSEGV in your FMU's fmi2DoStep) takes down the process it runs in.
Flown here, that is the child: it records through a `Forwarder`, which sends the rows to this
process's Recorder every FORWARD_ROWS rows (0.1 s of flight at 2 kHz), so that when the child dies
the recorder has every row up to the last 0.1 s, result.csv and summary.json are written as for any
failed flight, and the reason names the signal and the FMUs that are not ours.

The child runs in a process group of its own, so that a terminal's Ctrl-C reaches this process
only, which passes each SIGINT, SIGTERM and SIGHUP on to the child: the flight sees the same
signals, once each, as in one process (tools/cosim/interrupt.py).
"""

import faulthandler
import os
import pickle
import signal
import sys
import threading

import numpy as np

from fwmav.tools.cosim.interrupt import SIGNALS
from fwmav.tools.cosim.recording import STATUS_ERROR

FORWARD_ROWS = 200  # rows the child sends at a time: the master's exchange hands them over as often


class Forwarder:
    """The child's recorder: what a host calls on a Recorder, sent down a pipe to the real one."""

    def __init__(self, pipe):
        self.pipe, self.block_rows, self.pending = pipe, FORWARD_ROWS, []

    def send(self, *message):
        pickle.dump(message, self.pipe, protocol=pickle.HIGHEST_PROTOCOL)
        self.pipe.flush()

    def open(self, columns):
        self.send("open", list(columns))

    def append(self, row):
        self.pending.append(row)
        if len(self.pending) >= self.block_rows:
            self.extend(np.empty((0, len(row))))

    def extend(self, block):
        if self.pending:
            block, self.pending = np.concatenate([np.array(self.pending, dtype=float), block]), []
        self.send("extend", np.array(block, dtype=float))

    def write_some(self, rows):
        self.send("write_some", rows)

    def finish(self, status, end_time, reason, wall_time):
        if self.pending:
            self.extend(np.empty((0, len(self.pending[0]))))
        self.send("finish", status, end_time, reason, wall_time)


def fly_isolated(fly, recorder, request, pacer, suspects):
    """fly(recorder) -> Result, run in a forked child that records into `recorder` through a
    Forwarder; its Result, or the Result of what it recorded if it died (STATUS_ERROR, the reason
    naming the signal and `suspects`, the components whose FMUs are not ours). An exception the child
    raised is raised here; `pacer`'s state comes back from the child."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: fly, send, and leave without running this process's exit handlers
        try:
            os.close(read_end)
            os.setpgid(0, 0)
            faulthandler.disable()  # a crash is the parent's to report (pytest's handler would dump a traceback)
            with os.fdopen(write_end, "wb") as pipe:
                forwarder = Forwarder(pipe)
                try:
                    fly(forwarder)
                    if pacer is not None:
                        forwarder.send("pacer", {k: v for k, v in vars(pacer).items() if k != "idle"})
                except BaseException as error:  # every exception goes to the parent, to be raised there
                    forwarder.send("raise", _picklable(error))
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
    os.close(write_end)
    forwarding = threading.current_thread() is threading.main_thread()
    if forwarding:
        previous = {n: signal.getsignal(n) for n in SIGNALS}
        for number in SIGNALS:
            if previous[number] != signal.SIG_IGN:
                signal.signal(number, lambda number, frame: _pass_on(request, pid, number))
    result, raised, reaped = None, None, False
    try:
        with os.fdopen(read_end, "rb") as pipe:
            while True:
                try:
                    call, *args = pickle.load(pipe)
                except (EOFError, pickle.UnpicklingError):  # the child has ended, or died within a message
                    break
                if call == "raise":
                    raised = args[0]
                elif call == "pacer":
                    vars(pacer).update(args[0])
                else:
                    returned = getattr(recorder, call)(*args)
                    if call == "finish":
                        result = returned
        _, status = os.waitpid(pid, 0)
        reaped = True
    finally:
        if not reaped:  # this process failed (result.csv cannot be written): the child goes too
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        if forwarding:
            for number, handler in previous.items():
                signal.signal(number, handler)
    if raised is not None:
        raise raised
    if result is not None:
        return result
    recorder.flush()
    end = float(recorder.last[0]) if recorder.last is not None else 0.0
    how = f"was killed by {signal.Signals(os.WTERMSIG(status)).name}" if os.WIFSIGNALED(status) else "ended"
    return recorder.abort(
        STATUS_ERROR,
        f"the flight's process {how} after t = {end:.4f} s, without a result: native code crashed "
        f"(the FMUs not ours: {', '.join(suspects)})",
    )


def _pass_on(request, pid, number):
    """This process's handler while the child flies: note the first signal and pass each one on."""
    if request.signal is None:
        request.signal = number
    os.kill(pid, number)


def _picklable(error):
    try:
        pickle.dumps(error)
        return error
    except Exception:  # an exception that cannot cross to the parent goes as its text
        return RuntimeError(f"{type(error).__name__}: {error}")
