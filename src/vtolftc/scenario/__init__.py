"""The scenario: key declarations (``schema``), sections, validation and loading (``config``),
presets and sizing from the airframe (``sizing``)."""
