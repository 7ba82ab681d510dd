"""Adapters that take vtolftc's controllers into other simulators (optional extras)."""
