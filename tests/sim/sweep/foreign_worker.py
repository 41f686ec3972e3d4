"""A Dask worker that runs as another Unix user: ``python foreign_worker.py USER ADDRESS``.

The interpreter lives under root's 0700 home, so no other user can start it (``runuser``
fails at exec). This script starts as root, flies one short run (so that every module a
run needs is imported), then drops to USER (``setgid``/``setuid``), moves to a fresh
folder of USER's and runs ``dask worker ADDRESS --no-nanny`` in this very process.
"""

from __future__ import annotations

import os
import pwd
import sys
import tempfile


def main(user: str, address: str) -> None:
    import distributed.cli.dask_worker as dask_worker
    import distributed.worker  # noqa: F401  (imported while the files are readable)

    from sim.sweep.grid import build_points
    from sim.sweep.worker import execute_batch, make_task

    p = build_points("pitch_step", [1], [0.2], duration=0.05)[1]
    execute_batch([make_task(p.spec.to_dict(), p.run_id, None, is_baseline=False)])
    account = pwd.getpwnam(user)
    home = tempfile.mkdtemp(prefix="pitl-foreign-")
    os.chown(home, account.pw_uid, account.pw_gid)
    os.setgroups([])
    os.setgid(account.pw_gid)
    os.setuid(account.pw_uid)
    os.chdir(home)
    os.environ.update(HOME=home, TMPDIR=home)
    tempfile.tempdir = None
    sys.argv = ["dask-worker", address, "--no-nanny", "--nthreads", "1", "--no-dashboard"]
    sys.argv += ["--local-directory", home]
    dask_worker.main()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
