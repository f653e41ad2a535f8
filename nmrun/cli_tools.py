"""Sub-commands registered on `nmrun.cli.app` (placeholder: filled by its issue)."""

from __future__ import annotations
