"""Running: the flat records the compiled code reads (``records``), packing a scenario into them,
the compiled loop, ``simulate`` (``run``), the batch engine and the result object."""
