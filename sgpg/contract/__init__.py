"""The run folder's contract: every path (paths), the typed records of its documents (records), the checks of what is read (validate), atomic writes and deterministic JSON (files)."""
