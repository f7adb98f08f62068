"""A dask scheduler's address, checked by its form before anything connects (or dask is imported).

Accepted: ``tcp://HOST:PORT``, ``tls://HOST:PORT`` and ``HOST:PORT`` (tcp), HOST a name, an IPv4
address or an IPv6 one in brackets (``tcp://[::1]:8786``), PORT 1 to 65535.
"""

from __future__ import annotations

import re

from ctc.exceptions import InvalidConfig

__all__ = ["SCHEMES", "check_address"]

#: The protocols a scheduler's address may name.
SCHEMES = ("tcp", "tls")

_ADDRESS = re.compile(
    r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]{0,252}))"
    r":(?P<port>[0-9]{1,5})"
)


def check_address(address: object) -> str:
    """The address, if it has the form of a scheduler's (module docstring).

    Raises:
        InvalidConfig: anything else (an unknown protocol, no port, blanks, a port beyond 65535).
    """
    expected = "expected tcp://HOST:PORT (or tls://HOST:PORT) of a dask scheduler"
    if not isinstance(address, str):
        raise InvalidConfig("scheduler", f"{expected}, got {address!r}")
    match = _ADDRESS.fullmatch(address)
    if match is None:
        raise InvalidConfig("scheduler", f"{expected}, got {address[:200]!r}")
    scheme = match["scheme"]
    if scheme is not None and scheme.lower() not in SCHEMES:
        raise InvalidConfig("scheduler", f"{expected}: unknown protocol {scheme!r} in {address!r}", SCHEMES)
    if not 1 <= int(match["port"]) <= 65535:
        raise InvalidConfig("scheduler", f"{expected}: port {match['port']} is not in 1-65535 in {address!r}")
    return address
