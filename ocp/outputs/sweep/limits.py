"""What a sweep is allowed to ask for, checked before any variant is built or any folder touched.

- the **variant budget**: the number of variants (the product of the axes' counts, or the
  sample's size) and an estimate of the memory the sweep process holds for them (each finished
  row in the journal's index and again in the table, its CSV and Parquet buffers), against
  :data:`MAX_VARIANTS` (``OCP_SWEEP_MAX_VARIANTS`` raises it) and the memory budget of
  :mod:`ocp.spec.budget` (``--memory-budget``).  Both are known from the axes alone, so a grid of
  10⁸ points is refused at once instead of being built;
- the **integer leaves**: a leaf the spec file writes as an integer (an interval count, an
  iteration limit) stays an integer in every variant, so each of its values must be a whole
  number within the C ``int`` range the solvers read it into;
- ``--workers``: a whole number from 1 to :data:`MAX_WORKERS`; what runs is capped at the
  cores this process may use and at the number of variants;
- ``--scheduler``: a Dask address ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (an IPv6 host in
  brackets), parsed before the output folder is touched.

Every refusal is a :class:`~ocp.errors.SpecError` named by the flag (the command line exits 2).
"""
from __future__ import annotations

import ipaddress
import math
import os
import re
import urllib.parse

from ocp.errors import SpecError
from ocp.core.interrupts import check_interrupted

MAX_VARIANTS = 100_000
ENV_MAX_VARIANTS = "OCP_SWEEP_MAX_VARIANTS"
# bytes the sweep process holds per variant: its row in the journal's index and in the table
# (two dicts of about 30 entries), the CSV text and the Parquet columns built from them
ROW_BYTES = 12_000
MAX_WORKERS = 4096
C_INT = (-(2**31), 2**31 - 1)
SCHEMES = ("tcp", "tls")
_HOST = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9-]*[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]*[A-Za-z0-9])?)*$")


def max_variants() -> int:
    """The variant limit: ``OCP_SWEEP_MAX_VARIANTS`` from the environment, else :data:`MAX_VARIANTS`."""
    raw = os.environ.get(ENV_MAX_VARIANTS, "").strip()
    if not raw:
        return MAX_VARIANTS
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        raise SpecError(ENV_MAX_VARIANTS, f"expected a positive whole number of variants, got {raw!r}")
    return value


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_budget(counts: dict[str, int], flag: str) -> int:
    """The number of variants, or SpecError when it or its memory is over the budget.

    Parameters
    ----------
    counts : dict
        What makes the count: each ``--set`` path with its number of values (their product is
        the count), or ``{"--sample": N}``.
    flag : str
        The flag the refusal is named by (``--set`` or ``--sample``).
    """
    from ocp.spec.budget import budget_bytes

    total = math.prod(counts.values()) if counts else 0
    limit, memory = max_variants(), budget_bytes()
    estimate = total * ROW_BYTES
    if total <= limit and estimate <= memory:
        return total
    made = " × ".join(f"{n} ({p})" for p, n in counts.items())
    raise SpecError(flag, f"expected at most {limit} variants ({ENV_MAX_VARIANTS}) and at most "
                    f"{_gb(memory)} of sweep rows in memory (--memory-budget), got {total} variants "
                    f"[{made}] needing about {_gb(estimate)}")


def check_integer_leaf(path: str, values) -> None:
    """Refuse a value that an integer leaf cannot take (not whole, or beyond the C ``int`` range)."""
    lo, hi = C_INT
    for i, v in enumerate(values):
        if i % 4096 == 0:
            check_interrupted()
        if not (math.isfinite(v) and float(v).is_integer() and lo <= v <= hi):
            raise SpecError(f"--set {path}", f"expected whole numbers from {lo} to {hi} (the spec file "
                            f"writes this leaf as an integer), got {v:.6g}")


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
