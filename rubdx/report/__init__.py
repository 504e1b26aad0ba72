"""The report's library: the paper's figures (``figures``), the blade slots that ring
(``blades``), the evidence in full (``evidence``), a long recording's timeline (``timeline``) and
the HTML page (``page``).

Pure functions, arrays and settings in, a matplotlib Figure or an HTML string out (``evidence``
also asks a loaded model for its features); the command that reads inputs, re-simulates and
writes files is ``rubdx.commands.report`` (docs/contract.md, "Command line").
"""
