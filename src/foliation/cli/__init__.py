"""The ``foliation`` command line."""
