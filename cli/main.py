"""The `texbake` command group. Heavy libraries load only inside commands."""

from __future__ import annotations

import click

from texbake.cli.options import install_signal_handlers

# Stop signals are handled from the first moment texbake's own code runs.
install_signal_handlers()

from texbake._version import __version__  # noqa: E402
from texbake.cli.bake import bake  # noqa: E402
from texbake.cli.cache import cache  # noqa: E402
from texbake.cli.displace import displace  # noqa: E402
from texbake.cli.envmap import envmap  # noqa: E402
from texbake.cli.info import info  # noqa: E402
from texbake.cli.plan import plan  # noqa: E402
from texbake.cli.preview import preview  # noqa: E402
from texbake.cli.schema import schema  # noqa: E402
from texbake.cli.texture import texture  # noqa: E402
from texbake.cli.unwrap import unwrap  # noqa: E402
from texbake.cli.validate import validate  # noqa: E402
from texbake.cli.warmup import warmup  # noqa: E402


def _show_usage_error(self: click.UsageError, file: object = None) -> None:
    """Usage errors on one line, as every other error: `texbake: error: COMMAND: message (see --help)`."""
    import sys

    command = self.ctx.command_path if self.ctx is not None else "texbake"
    line = f"{command}: {self.format_message()} (see {command} --help)"
    if "--json" in sys.argv[1:]:  # the options are not parsed yet: `--json` still gets its document
        import json

        click.echo(json.dumps({"error": line, "errors": [line], "exit_code": self.exit_code}, indent=2))
    click.echo(f"texbake: error: {line}", err=True)


# Click prints three lines (usage, a hint, the error); a pipeline log wants the one that matters.
click.UsageError.show = _show_usage_error  # type: ignore[method-assign]


class _Group(click.Group):
    """The command group; `--debug` is accepted anywhere before `--` (after the subcommand too)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        end = args.index("--") if "--" in args else len(args)
        if "--debug" in args[:end]:
            args = ["--debug"] + [a for a in args[:end] if a != "--debug"] + args[end:]
        return super().parse_args(ctx, args)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="texbake")
@click.option("--debug", is_flag=True, help="Show tracebacks and library warnings (anywhere on the line).")
def cli(debug: bool) -> None:
    """Texture baking for game-asset and VFX pipelines.

    Exit codes: 0 success, 1 a job failed, 2 bad usage or config, 128+N stopped by signal N.
    """
    from texbake.cli.options import quiet_libraries

    if not debug:
        quiet_libraries()


for _command in (bake, plan, cache, validate, info, displace, schema, texture, unwrap, envmap, preview, warmup):
    cli.add_command(_command)
