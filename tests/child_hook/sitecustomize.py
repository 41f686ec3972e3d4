"""Test hook on the PYTHONPATH of every process the tests start: it counts JSBSim FDMs.

``tests/conftest.py`` puts this folder first on ``PYTHONPATH`` and names a file in
``PITL_TEST_FDM_LOG`` for each test. A ``jsbsim.FGFDMExec`` created in a child process (a
``pitl`` command, ``python -c``, a pool or Dask worker) appends a line to that file, so a test
that flies JSBSim in a subprocess without the ``jsbsim`` marker fails like one that flies it in
the test process. Without ``PITL_TEST_FDM_LOG`` nothing is changed.
"""

from __future__ import annotations

import os
import sys

_LOG = os.environ.get("PITL_TEST_FDM_LOG")


class _CountFDMs:
    """Meta-path finder: when ``jsbsim`` is imported, wrap its ``FGFDMExec``, then step aside."""

    def find_spec(self, name, path, target=None):
        if name != "jsbsim":
            return None
        sys.meta_path.remove(self)
        import importlib.util

        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_count(module):
            exec_module(module)
            real = module.FGFDMExec

            def counted(*args, **kwargs):
                try:
                    with open(_LOG, "a") as log:
                        log.write(f"{os.getpid()}\n")
                except OSError:  # a process that may not write there (a worker run as another user)
                    pass
                return real(*args, **kwargs)

            module.FGFDMExec = counted

        spec.loader.exec_module = exec_and_count
        return spec


if _LOG:
    sys.meta_path.insert(0, _CountFDMs())
