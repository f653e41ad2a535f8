"""The ``name`` of a parameter set, protocol or sweep spec (a pydantic constrained string).

Its own module so that the protocol schema can use it without building the parameter
schema's models.
"""

from __future__ import annotations

import unicodedata
from typing import Annotated

from pydantic import AfterValidator, Field


def _plain_name(value: str) -> str:
    """A name labels output and builds default file names: no path, no control codes."""
    if any(c in value for c in "/\\") or any(unicodedata.category(c) == "Cc" for c in value):
        raise ValueError(
            "a name is a label, not a path: no '/', '\\' or control characters (escape codes)"
        )
    return value


#: the ``name`` of a parameter set, protocol or sweep spec
Name = Annotated[str, Field(min_length=1, max_length=100), AfterValidator(_plain_name)]
