"""
Substitutes for ros2 verbs, for a pip install without ros2cli.

``iwip param``, ``node``, ``topic``, ``bag``, ``switch`` (``ros2 lifecycle set``) and
``recover`` (``ros2 bag reindex``).
"""
