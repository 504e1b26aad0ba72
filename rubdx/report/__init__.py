"""The report's library: the paper's figures (``figures``) and the HTML page (``page``).

Pure functions, arrays and settings in, a matplotlib Figure or an HTML string out; the command
that reads inputs, re-simulates and writes files is ``rubdx.commands.report`` (docs/contract.md,
"Command line").
"""
