"""The limits on what one input may make nmrun read, expand, allocate or spawn.

A small file can describe a huge amount of work: YAML aliases that expand to billions of
values, nested ``repeat`` counts, a sweep grid of 10^8 points, a compressed HDF5 dataset
of 80 GB. Each such input is measured *before* it is expanded and refused with an
:class:`~nmrun.errors.InputError` that names the limit (:func:`exceeded`), so that a bad
file costs a one-line error, not the machine's memory. Every limit is declared here,
once; the messages quote these names and docs/commands.md lists them.
"""

from __future__ import annotations

import reprlib
from typing import Any

from nmrun.errors import InputError

#: bytes of one YAML file (parameter set, protocol, sweep spec, targets, calibration spec)
MAX_YAML_BYTES = 4 * 2**20
#: nesting depth of mappings and sequences in one YAML document (after aliases)
MAX_YAML_DEPTH = 64
#: alias references (``*name``) in one YAML document
MAX_YAML_ALIASES = 1000
#: values (scalars, mappings, sequences) of one YAML document once its aliases are expanded
MAX_YAML_NODES = 1_000_000
#: files in one ``extends:`` chain
MAX_EXTENDS_DEPTH = 32
#: steps of a protocol with every ``repeat`` expanded
MAX_PROTOCOL_STEPS = 100_000
#: integration time steps of one protocol (duration / dt_s)
MAX_TIME_STEPS = 50_000_000
#: bytes of the arrays one run (or batch) allocates for its results, and of the datasets
#: one command reads from one HDF5 file
MAX_ALLOC_BYTES = 4 * 2**30
#: objects (groups, datasets, links) nmrun walks in one HDF5 file it reads
MAX_H5_OBJECTS = 100_000
#: samples of one sweep (grid points, Morris or Sobol rows), and Morris candidate rows
MAX_SWEEP_SAMPLES = 1_000_000
#: Morris candidate trajectories when ``optimal_trajectories`` picks among them (SALib
#: compares every pair: memory and time grow with the square)
MAX_MORRIS_CANDIDATES = 2000
#: local worker processes per available core (``nmrun sweep --workers``)
MAX_WORKERS_PER_CORE = 2
#: characters of a value echoed in an error message
MAX_ECHO_CHARS = 80
#: characters of one error line
MAX_MESSAGE_CHARS = 1000
#: seconds a dask sweep waits while its scheduler has no live worker
#: (``NMRUN_DASK_NO_WORKER_TIMEOUT_S`` overrides)
DASK_NO_WORKER_TIMEOUT_S = 120.0

#: name -> value, as documented
ALL: dict[str, float] = {
    k: v for k, v in dict(globals()).items() if k.isupper() and isinstance(v, int | float)
}


def human_bytes(n: float) -> str:
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} bytes"


def exceeded(where: str, what: str, value: float, limit: str, unit: str = "") -> InputError:
    """``where: what is <value>, above the limit <limit> = <limit value>`` as an InputError."""
    lim = ALL[limit]
    if unit == "bytes":
        val, lim_txt = human_bytes(value), human_bytes(lim)
    else:
        val, lim_txt = f"{value:.4g}", f"{lim:g}"
    return InputError(f"{where}: {what} is {val}, above the limit {limit} = {lim_txt}")


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = MAX_ECHO_CHARS
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxtuple = 3, 6, 6, 6


def short(value: Any, limit: int = MAX_ECHO_CHARS) -> str:
    """A repr of ``value`` of at most ``limit`` characters (a long string says its length);
    large containers are abbreviated without being walked."""
    if isinstance(value, str):
        if len(value) + 2 <= limit:
            return repr(value)
        return f"{value[: max(limit - 30, 8)]!r}... ({len(value)} characters)"
    return clip(_REPR.repr(value), limit)


def clip(text: str, limit: int | None = MAX_ECHO_CHARS, mark: str = "...") -> str:
    """``text`` cut to ``limit`` characters, ``mark`` marking the cut (None: as it is)."""
    if limit is None or len(text) <= limit:
        return text
    return text[: max(limit - len(mark), 0)] + mark
