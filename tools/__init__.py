"""fwmav.tools: the master, the hosts, the experiments and the command line."""

import signal
import sys

if "--multiprocessing-fork" in sys.orig_argv:  # a process that multiprocessing spawned, such as a campaign's
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Dask worker: its command handles Ctrl-C (campaign/execute.py)
