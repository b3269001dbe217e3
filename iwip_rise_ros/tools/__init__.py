"""The ``iwip`` command line: one module a command, and the helpers they share."""
