"""The application layer: one module per command, each assembling everything a run produces.

Each function takes what a user names (a problem, an output directory, options), checks
the input and the output location before any computation, runs the library, writes the
result through :mod:`rollerblader_ocp.results.directory`, and returns a report: the summary, its
provenance (problem file, SHA-256, software versions), the failure reason and the
baseline comparison.  The CLI, a Python user, a test and a sweep call these functions in
the same way.  SIGINT and SIGTERM stop a run at once
(:class:`~rollerblader_ocp.core.errors.Interrupted`); nothing is then written.
"""
