"""Read-back: tables and figures built from the logged runs, written into the README."""
