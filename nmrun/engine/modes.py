"""Drive modes of a protocol time step, as the kernel reads them (one int8 per step), and
the other per-step drive rows the protocol grid makes for it.

Their own module (in the compile-cache key), so that editing the protocol schema does not
throw the compiled kernel away.
"""

from __future__ import annotations

from nmrun.slots import Slot, SlotSpace, bind

MODE_REST = 0
MODE_TARGET_FRACTION = 1
MODE_TARGET_NM = 2
MODE_EXCITATION = 3
MODE_STIMULATE = 4
MODE_PULSES = 5  # value 1 at the step a pulse starts, 0 between (stimulate pulses_ms)

#: Per-step drive attributes beside the mode and value: the rows of the protocol grid's
#: ``drive`` array, which the kernel reads as ``D[:, k]`` (the engine's layout lists this
#: space with the kernel's other ones)
DRIVE_SPACE = SlotSpace(
    "D",
    (
        Slot("INTENSITY", "1", "fraction of the units a stimulate step reaches (largest first)"),
        Slot("UNTIL_FRACTION", "1", "task-failure threshold, fraction of the target (NaN: none)"),
        Slot("UNTIL_STEPS", "steps", "steps below the threshold that end the run"),
    ),
)
D_INTENSITY, D_UNTIL_FRACTION, D_UNTIL_STEPS = bind(
    DRIVE_SPACE, "INTENSITY", "UNTIL_FRACTION", "UNTIL_STEPS"
)
