"""Parameter sets: the schema, loading (``extends:``, ``--set``), per-unit tables.

``Params`` is loaded on first use (PEP 562): the protocol commands import
:mod:`nmrun.params.loading` for YAML and should not pay for building the parameter
schema's models (~15-50 ms at start-up).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from nmrun.params.schema import Params

__all__ = ["Params"]


def __getattr__(name: str) -> Any:
    if name == "Params":
        from nmrun.params.schema import Params

        return Params
    raise AttributeError(f"module 'nmrun.params' has no attribute {name!r}")
