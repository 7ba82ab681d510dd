"""What every layer reads: the flat records of the compiled code (``records``), the declaration of a
scenario key (``schema``), signal expressions (``expressions``), the metric windows (``windows``),
and output files that are whole or absent (``outputs``). Nothing here imports another part of vtolftc
but ``errors``."""
