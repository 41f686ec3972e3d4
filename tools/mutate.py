"""``make mutate PKG=<shard>``: mutation testing (mutmut 3) of one shard, in a copy of the tree.

The shards are ``[tool.pitl.mutate.shards]`` in pyproject.toml: the files to mutate, the files
left alone, and the fast tests of the shard's area. Each shard runs in its own folder,
``build/mutate/<shard>/`` (the files of a commit, HEAD unless ``--rev`` says otherwise, and the
built extensions), with a ``[tool.mutmut]`` section written for it there, so shards can run side by side
and nothing in the checkout changes. mutmut runs the area's tests once with coverage of every
function, then each mutant against only the tests that ran its function. Results stay in that
folder: a second run re-tests only what changed.

Usage: ``tools/mutate.py SHARD [--only GLOB ...] [--jobs N] [--rev REV]``; ``--only`` narrows the shard to
some of its files (``--only pilots/delays.py``). Prints mutmut's summary, then every surviving
mutant's diff, and exits 0 (a survivor is a finding, not a failure).
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import subprocess
import sys
import tarfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = Path(sys.executable)
MUTMUT = PYTHON.with_name("mutmut")


def toml_list(values: list[str]) -> str:
    return "[" + ", ".join('"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values) + "]"


def copy_tree(work: Path, rev: str) -> None:
    """The tracked files of commit ``rev`` and the built extensions, into ``work``.

    A committed tree, not the working tree: in a checkout that several people edit at once, the
    working tree can be half-way through someone's change. A file whose content is unchanged is
    left alone (mutmut re-mutates a file whose mtime changed).
    """
    archive = subprocess.run(
        ["git", "archive", "--format=tar", rev], cwd=ROOT, check=True, capture_output=True
    )
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            data = tar.extractfile(member).read()  # type: ignore[union-attr]
            dst = work / member.name
            if dst.is_file() and dst.read_bytes() == data:
                continue
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(data)
    for so in ROOT.glob("sim/**/*.so"):  # built from the working tree's .pyx (make install)
        dst = work / so.relative_to(ROOT)
        if not dst.is_file() or dst.read_bytes() != so.read_bytes():
            shutil.copy2(so, dst)


def mutmut_section(shard: dict, common: dict, only: list[str] | None) -> str:
    return "\n".join(
        [
            "",
            "[tool.mutmut]",
            f"source_paths = {toml_list(common['copy'])}",
            f"only_mutate = {toml_list(only or shard['mutate'])}",
            f"do_not_mutate = {toml_list(shard.get('skip', []))}",
            f"pytest_add_cli_args = {toml_list(common['pytest_args'])}",
            f"pytest_add_cli_args_test_selection = {toml_list(shard['tests'])}",
            # a changed shard (its tests, its files) re-tests every mutant: no stale verdicts
            'on_dependency_change = "rerun"',
            "",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pitl"]["mutate"]
    shards = config["shards"]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("shard", choices=sorted(shards))
    parser.add_argument("--only", nargs="+", metavar="GLOB", help="mutate only these of the shard's files")
    parser.add_argument("--jobs", type=int, default=max(1, (os.cpu_count() or 2) - 1))
    parser.add_argument("--rev", default="HEAD", help="the commit whose files are mutated (default HEAD)")
    args = parser.parse_args(argv)
    work = ROOT / "build" / "mutate" / args.shard
    copy_tree(work, args.rev)
    pyproject = work / "pyproject.toml"
    text = pyproject.read_text().split("\n[tool.mutmut]\n")[0]
    pyproject.write_text(text.rstrip("\n") + "\n" + mutmut_section(shards[args.shard], config, args.only))
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    subprocess.run([str(MUTMUT), "run", "--max-children", str(args.jobs)], cwd=work, env=env, check=True)
    results = subprocess.run(
        [str(MUTMUT), "results"], cwd=work, env=env, check=True, capture_output=True, text=True
    ).stdout
    print(results)
    for line in results.splitlines():
        name, _, status = line.strip().partition(": ")
        if status == "survived":
            subprocess.run([str(MUTMUT), "show", name], cwd=work, env=env, check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
