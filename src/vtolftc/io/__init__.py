"""Files and figures: run folders (lock, atomic writes, manifest), figures, animation."""
