"""
The paper's workflows.

``iwip sim``, ``experiment``, ``report``, ``reproduce``, ``tune``, ``sweep``,
``robustness``, ``replay``.
"""
