"""fwmav.tools: the master, the hosts, the experiments and the command line."""

import signal
import sys
import threading

# A process that multiprocessing spawned, such as a campaign's Dask worker, ignores Ctrl-C: its command
# handles it (campaign/execute.py). Only the main thread may set that; where the first import is in
# another (Dask unpickles a task over 10 MiB in a thread), SIGINT stays blocked as its spawner had it.
if "--multiprocessing-fork" in sys.orig_argv and threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
