"""pitl simulation engine: JSBSim adapter, run loop, logs, review, sweeps and the CLI."""

__version__ = "0.1.0"
