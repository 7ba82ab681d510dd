"""Control laws. Each law is a compiled step function over flat arrays (``vtolftc.base.records``);
``vtolftc.control.registry`` names them for the Python side."""
