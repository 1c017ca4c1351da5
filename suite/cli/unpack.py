"""`suite unpack`: a packed stopped run into a results directory, checked as untrusted input first."""

from __future__ import annotations

from pathlib import Path

from suite.cli.common import console


def add_parser(commands) -> None:
    unpack = commands.add_parser("unpack", help="a file of `suite pack` into a results directory, to resume with "
                                                "the command that started it")
    unpack.add_argument("file", type=Path, metavar="FILE", help="a file written by `suite pack`")
    unpack.add_argument("--results", type=Path, default=Path("results"), help="results directory (default ./results)")
    unpack.add_argument("--replace", action="store_true",
                        help="replace a stored run of the same key that is neither running nor finished")
    unpack.add_argument("--dry-run", action="store_true", help="check the file and say what it holds; write nothing")


def run(args) -> int:
    from suite.run.carry import describe, unpack
    if args.dry_run:
        manifest = describe(args.file)
        run = manifest["run"]
        console.print(f"{args.file}: {run['env']}/{run['method']}/seed-{run['seed']} ({run['profile']}) at "
                      f"{manifest['env_steps']:,} steps, episode {manifest['episodes']}, {len(manifest['files'])} "
                      "files (contents checked on unpack); nothing was written", highlight=False)
        return 0
    key, target, manifest = unpack(args.file, args.results, replace=args.replace)
    console.print(f"unpacked {key} at {manifest['env_steps']:,} steps into {target}; resume it with the command that "
                  "started it", highlight=False)
    return 0
