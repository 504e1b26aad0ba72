"""The command layer: the ``rubdx`` console command and one module per subcommand.

Everything that reads a config dict lives here: each subcommand parses its resolved hydra config
into typed settings at the edge, calls the library (``rubdx.datagen``, ``rubdx.features``,
``rubdx.models``, ``rubdx.report``) with typed arguments, runs pools and progress bars, writes
tables and picks the exit code. No library module imports this package
(``tests/test_layers.py``).
"""
