"""Entry points: the ``o3dcage`` / ``o3dcage-verify`` CLI, ``o3dcage-bench`` and the sweep summary."""
