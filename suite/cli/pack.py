"""`suite pack`: a stopped run as one checksummed file, to carry to another machine (suite/run/carry.py)."""

from __future__ import annotations

from pathlib import Path

from suite.cli.common import console


def add_parser(commands) -> None:
    pack = commands.add_parser("pack", help="a stopped run as one checksummed file that `suite unpack` resumes "
                                            "elsewhere")
    pack.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="<results>/<profile>/<env>/<method>/seed-<n>")
    pack.add_argument("--out", type=Path, required=True, metavar="FILE",
                      help="the file to write (replaced atomically; the suite names it *.runpack)")


def run(args) -> int:
    from suite.run.carry import pack
    packed = pack(args.run_dir, args.out)
    console.print(f"packed {packed.key} at {packed.env_steps:,} steps, episode {packed.episodes}: {packed.files} "
                  f"files, {packed.bytes_in / 2**20:.1f} MiB into {packed.bytes_out / 2**20:.1f} MiB, {args.out}",
                  highlight=False)
    return 0
