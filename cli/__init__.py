"""The `texbake` command line: click commands only, one module per command."""
