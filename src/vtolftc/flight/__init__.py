"""The law on a flight computer: the compiled laws as C99 (``csource``, translated by ``transpile``), one
scenario's law exported as a folder a flight computer builds (``export``, ``vtolftc export-c``), and its
Python twin ``CController`` (``twin``) that steps the exported C as ``vtolftc.Controller`` steps the law."""

from .twin import CController

__all__ = ["CController"]
