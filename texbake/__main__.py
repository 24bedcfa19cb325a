"""`python -m texbake` runs the CLI."""

try:
    from texbake.cli.main import cli
except ModuleNotFoundError as exc:  # the checkout's texbake/ shadows the installed package
    if exc.name != "texbake.cli":
        raise
    raise SystemExit(
        "texbake: this texbake/ is a source folder without its command line (cli/ installs as texbake.cli): "
        "run the installed `texbake`, `python -P -m texbake`, or `pip install -e .` here"
    ) from None

cli()
