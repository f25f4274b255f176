"""Where a sweep may run, checked before any variant is built or any folder touched.

(What it may vary, the variant budget and the integer leaves, is the plan's:
:mod:`ocp.spec.axes`.)

- ``--workers``: a whole number from 1 to :data:`MAX_WORKERS`; what runs is capped at the
  cores this process may use and at the number of variants;
- ``--scheduler``: a Dask address ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (an IPv6 host in
  brackets), parsed before the output folder is touched.

Every refusal is a :class:`~ocp.errors.SpecError` named by the flag (the command line exits 2).
"""
from __future__ import annotations

import ipaddress
import re
import urllib.parse

from ocp.errors import SpecError

MAX_WORKERS = 4096
SCHEMES = ("tcp", "tls")
_HOST = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9-]*[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]*[A-Za-z0-9])?)*$")


def check_workers(workers) -> None:
    """Refuse a ``--workers`` that is not a whole number from 1 to :data:`MAX_WORKERS`."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise SpecError("--workers", f"expected a whole number of workers from 1 to {MAX_WORKERS}, got {workers}")


def worker_count(workers: int | None, variants: int, cores: int) -> tuple[int, str]:
    """The workers to start and, when the asked ``workers`` was lowered, a note saying why."""
    asked = cores if workers is None else workers
    n = max(1, min(asked, cores, max(1, variants)))
    if workers is None or n == workers:
        return n, ""
    why = (f"the {cores} core{'s' if cores != 1 else ''} this process may use" if n == cores
           else f"the {n} variant{'s' if n != 1 else ''}")
    return n, f"--workers {workers} capped at {n}: {why}"


def check_scheduler(address) -> str | None:
    """The Dask scheduler address, checked: ``tcp://HOST:PORT`` or ``tls://HOST:PORT``.

    ``HOST`` is a name, an IPv4 address or an IPv6 address in brackets (``tcp://[::1]:8786``).
    Returns the address as given (None stays None).

    Raises
    ------
    SpecError
        Named ``--scheduler``, saying what was expected.
    """
    if address is None:
        return None
    expected = "expected tcp://HOST:PORT or tls://HOST:PORT (an IPv6 HOST in brackets)"
    text = str(address).strip()
    try:
        parts = urllib.parse.urlsplit(text)
        port = parts.port
    except ValueError as err:
        raise SpecError("--scheduler", f"{expected}, got {text!r} ({err})") from None
    if parts.scheme not in SCHEMES or not parts.hostname or port is None or port == 0:
        raise SpecError("--scheduler", f"{expected}, got {text!r}")
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username or parts.password:
        raise SpecError("--scheduler", f"{expected}, got {text!r} (nothing after the port)")
    host = parts.hostname
    if "[" in parts.netloc:
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise SpecError("--scheduler", f"{expected}, got {text!r} ({host!r} in brackets is not an "
                            "IPv6 address)") from None
    elif not _HOST.match(host):
        raise SpecError("--scheduler", f"{expected}, got {text!r} ({host!r} is not a host name or address)")
    return text
