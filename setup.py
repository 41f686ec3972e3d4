"""Optional compiled run loop (``sim._fastloop``); pitl works without it (pure Python)."""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class OptionalBuildExt(build_ext):
    """Build the extension if a compiler is there; otherwise warn and install without it."""

    def run(self):
        try:
            super().run()
        except Exception as exc:  # no compiler, no Python headers, ...
            self.warn(f"pitl: compiled run loop not built ({exc}); using the pure-Python loop")

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as exc:
            self.warn(f"pitl: {ext.name} not built ({exc}); using the pure-Python loop")


def extensions():
    try:
        from Cython.Build import cythonize
    except ImportError:
        return []
    return cythonize([Extension("sim._fastloop", ["sim/_fastloop.pyx"], extra_compile_args=["-O3"])],
                     language_level=3, quiet=True)


setup(ext_modules=extensions(), cmdclass={"build_ext": OptionalBuildExt})
