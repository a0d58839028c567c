"""The run pipeline: the stage declaration (stage), the one runner (runner), the ledger of finished stages (ledger) and `sgpg run` (harness)."""
