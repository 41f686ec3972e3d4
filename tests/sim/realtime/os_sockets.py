"""The operating system's own list of listening TCP sockets (Linux ``/proc/net/tcp{,6}``), by process tree."""

from __future__ import annotations

import ipaddress
import os
import socket
import struct
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

LISTEN = "0A"


def _descendants(pid: int) -> set[int]:
    """``pid`` and every process below it."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, grew = {pid}, True
    while grew:
        more = {p for p, parent in parents.items() if parent in tree} - tree
        tree |= more
        grew = bool(more)
    return tree


def _inodes(pids: set[int]) -> set[str]:
    found = set()
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                found.add(link[8:-1])
    return found


def _address(hex_ip: str) -> str:
    raw = bytes.fromhex(hex_ip)
    words = struct.unpack(f"<{len(raw) // 4}I", raw)  # the kernel prints each 32-bit word in host order
    packed = struct.pack(f">{len(words)}I", *words)
    return str(ipaddress.ip_address(packed))


def listening_sockets(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket in LISTEN state held by ``pid`` or a process below it."""
    inodes = _inodes(_descendants(pid))
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == LISTEN and inode in inodes:
                ip, port = local.split(":")
                found.add((_address(ip), int(port, 16)))
    return found


def sockets_while_running(process: subprocess.Popen, every: float = 0.02) -> set[tuple[str, int]]:
    """Every listening socket the process tree held at any sample, until ``process`` ends."""
    seen: set[tuple[str, int]] = set()
    while process.poll() is None:
        seen |= listening_sockets(process.pid)
        time.sleep(every)
    return seen


def wait_for_sockets(
    pid: int, enough: Callable[[set[tuple[str, int]]], bool], alive: Callable[[], bool], limit: float = 60.0
) -> set[tuple[str, int]]:
    """Poll the listening sockets of ``pid``'s tree until ``enough(sockets)`` (fail after ``limit`` s)."""
    deadline = time.monotonic() + limit
    while True:
        now = listening_sockets(pid)
        if enough(now):
            return now
        assert alive(), f"the process ended before listening; it held {now}"
        assert time.monotonic() < deadline, f"after {limit} s the process listens on {now} only"
        time.sleep(0.05)


def ipv6_loopback() -> bool:
    """Whether this machine can listen on ``::1``."""
    try:
        with socket.socket(socket.AF_INET6) as s:
            s.bind(("::1", 0))
    except OSError:
        return False
    return True
