"""Viewer addresses, ports and bind addresses: the one parser behind ``--url``, ``--live`` and ``--bind``.

A Rerun viewer's gRPC address is ``SCHEME://HOST:PORT/proxy`` (:func:`parse_viewer_url`):

* SCHEME is ``rerun``, ``rerun+http`` or ``rerun+https`` (what Rerun 0.41's gRPC sink takes);
* HOST is an IPv4 address (four numbers 0-255), an IPv6 address in brackets (``[::1]``) or a
  host name (letters, digits and hyphens in dot-separated labels of at most 63 characters);
* PORT is a number 1..65535 (:func:`parse_port`);
* the path is ``/proxy``, with no user, query or fragment.

A listening server binds an IP address of this machine (:func:`parse_bind`), by default
:data:`DEFAULT_BIND` (loopback only); :func:`client_host` is where a client on this machine
reaches it.
"""

from __future__ import annotations

import ipaddress
import re
from typing import NamedTuple

from pilots.errors import ConfigError

SCHEMES = ("rerun", "rerun+http", "rerun+https")
DEFAULT_BIND = "127.0.0.1"
"""Where pitl's servers listen unless ``--bind`` says otherwise: this machine only."""
URL_FORM = "rerun[+http|+https]://HOST:PORT/proxy (e.g. rerun+http://127.0.0.1:9876/proxy)"

_URL = re.compile(
    r"(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://(?P<host>\[[^\]]*\]|[^:/\[\]]*)(?::(?P<port>[^/]*))?(?P<path>/.*)?"
)
_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")
_DIGITS = re.compile(r"[0-9]{1,5}")


class ViewerAddress(NamedTuple):
    """A parsed viewer address (:func:`parse_viewer_url`).

    Attributes
    ----------
    scheme : str
        ``rerun``, ``rerun+http`` or ``rerun+https``.
    host : str
        The host as written (an IPv6 address without its brackets).
    port : int
        The gRPC port.
    """

    scheme: str
    host: str
    port: int

    @property
    def url(self) -> str:
        """The address as Rerun takes it: ``SCHEME://HOST:PORT/proxy``."""
        return f"{self.scheme}://{url_host(self.host)}:{self.port}/proxy"


def url_host(host: str) -> str:
    """``host`` as written in a URL: an IPv6 address in brackets.

    Parameters
    ----------
    host : str
        A host name or an IP address.
    """
    return f"[{host}]" if ":" in host else host


def _bad_url(url: object, flag: str, why: str) -> ConfigError:
    return ConfigError(f"{flag} needs a viewer address {URL_FORM}: {why}, got {url!r}")


def _check_host(host: str) -> str | None:
    """Why ``host`` (as written between ``//`` and the port) is not a host, or None."""
    if host.startswith("["):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            return "the IPv6 address in brackets is not one"
        return None
    if not host:
        return "no host"
    if re.fullmatch(r"[0-9.]+", host):
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            return "the IPv4 address needs four numbers 0-255"
        return None
    labels = host.split(".")
    if len(host) > 253 or not all(_LABEL.fullmatch(label) for label in labels):
        return "the host is not an IP address or a host name (letters, digits, hyphens)"
    return None


def parse_viewer_url(url: str, flag: str) -> ViewerAddress:
    """Parse a viewer's gRPC address ``rerun[+http|+https]://HOST:PORT/proxy`` (module docstring).

    Parameters
    ----------
    url : str
        The address.
    flag : str
        The flag that gave it, named in the message.

    Returns
    -------
    ViewerAddress

    Raises
    ------
    ConfigError
        Another scheme, a host that is not an IPv4 address, a bracketed IPv6 address or a host
        name, a port outside 1..65535, or a path other than ``/proxy``.
    """
    match = _URL.fullmatch(str(url))
    if match is None and "://[" in str(url) and "]" not in str(url):
        raise _bad_url(url, flag, "an IPv6 address needs its closing ]")
    if match is None:
        raise _bad_url(url, flag, "not SCHEME://HOST:PORT/proxy")
    if match["scheme"] not in SCHEMES:
        raise _bad_url(url, flag, f"the scheme must be one of {', '.join(SCHEMES)}")
    why = _check_host(match["host"])
    if why is not None:
        raise _bad_url(url, flag, why)
    if match["port"] is None:
        raise _bad_url(url, flag, "no port")
    port = _port_number(match["port"])
    if port is None:
        raise _bad_url(url, flag, "the port must be a number 1-65535")
    if match["path"] != "/proxy":
        raise _bad_url(url, flag, "the path must be /proxy")
    return ViewerAddress(match["scheme"], match["host"].strip("[]"), port)


def _port_number(text: str, high: int = 65535) -> int | None:
    if not _DIGITS.fullmatch(text):
        return None
    port = int(text)
    return port if 1 <= port <= high else None


def parse_port(text: str, flag: str, high: int = 65535) -> int:
    """A TCP port number 1..``high`` written in ASCII digits.

    Parameters
    ----------
    text : str
        The port.
    flag : str
        The flag that gave it, named in the message.
    high : int
        The largest port allowed (65534 where PORT + 1 is used too).

    Raises
    ------
    ConfigError
        Not a number 1..``high``.
    """
    port = _port_number(str(text), high)
    if port is None:
        raise ConfigError(f"{flag} needs a port 1-{high}, got {text!r}")
    return port


def parse_bind(text: str, flag: str = "--bind") -> str:
    """An IP address to listen on (``127.0.0.1``, ``::1``, ``0.0.0.0`` for every IPv4 interface...).

    Parameters
    ----------
    text : str
        The address (no brackets, no port, no zone).
    flag : str
        The flag that gave it, named in the message.

    Returns
    -------
    str
        The address in its canonical form.

    Raises
    ------
    ConfigError
        Not an IPv4 or IPv6 address.
    """
    try:
        if "%" in str(text):  # a zone (fe80::1%eth0): the rerun binary takes none
            raise ValueError(text)
        return str(ipaddress.ip_address(str(text)))
    except ValueError:
        raise ConfigError(
            f"{flag} needs an IP address of this machine (127.0.0.1, ::1; 0.0.0.0 or :: for "
            f"every interface), got {text!r}"
        ) from None


def client_host(bind: str) -> str:
    """Where a client on this machine reaches a server bound to ``bind`` (loopback for a wildcard).

    Parameters
    ----------
    bind : str
        A bind address (:func:`parse_bind`).
    """
    address = ipaddress.ip_address(bind)
    if address.is_unspecified:
        return "::1" if address.version == 6 else "127.0.0.1"
    return str(address)


def grpc_url(host: str, port: int) -> str:
    """``rerun+http://HOST:PORT/proxy``.

    Parameters
    ----------
    host : str
        A host name or an IP address.
    port : int
        The gRPC port.
    """
    return ViewerAddress("rerun+http", host, port).url


__all__ = [
    "DEFAULT_BIND",
    "SCHEMES",
    "ViewerAddress",
    "client_host",
    "grpc_url",
    "parse_bind",
    "parse_port",
    "parse_viewer_url",
    "url_host",
]
