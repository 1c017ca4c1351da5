"""`suite eval RUN_DIR`: play a trained agent without exploration, print its returns, and optionally write a
video (headless) or open a window. The agent is rebuilt by the code that trained it, from the run's own
stored configuration and checkpoint."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from suite.cli.common import console, errors
from suite.core.errors import UsageError

RENDER_ADVICE = ("MuJoCo renders headless with MUJOCO_GL=egl (or osmesa where OSMesa is installed); Box2D and "
                 "classic-control tasks render through pygame")


def add_parser(commands) -> None:
    evaluate = commands.add_parser("eval", help="play a trained agent: its returns, a video (--video) or a window")
    evaluate.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                          help="<results>/<profile>/<env>/<method>/seed-<n>, or the method's directory when it holds "
                               "one seed")
    evaluate.add_argument("--episodes", type=int, default=None,
                          help="episodes to play (default: as many as the run's evaluations)")
    evaluate.add_argument("--seed", type=int, default=None,
                          help="seed of the first episode, the next ones +1 (default: the seeds of the run's last "
                               "evaluation, so that a finished run's returns repeat it where its agent learnt nothing "
                               "since; eval says when it did)")
    evaluate.add_argument("--video", nargs="?", const="", default=None, metavar="PATH",
                          help="write the episodes as an MP4 (default PATH: RUN_DIR/videos/eval.mp4)")
    evaluate.add_argument("--render", choices=("human",), default=None, help="human: show the episodes in a window")
    evaluate.add_argument("--fps", type=int, default=30, help="frames per second of the video (default 30)")


def _writer(path: Path, fps: int):
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise UsageError("--video needs imageio with ffmpeg: pip install 'imageio[ffmpeg]' (in the dev extra)") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=1)
    except Exception as error:  # noqa: BLE001 - a missing ffmpeg backend, whatever imageio raises
        raise UsageError(f"--video cannot write {path}: {error}; pip install 'imageio[ffmpeg]'") from None


def _seed_directory(path: Path) -> Path:
    """A run's directory: `path` itself, or the one seed-<n> run a method's directory holds (the path
    `suite run` prints); several seeds are named for the user to choose."""
    path = Path(path)
    if (path / "config.json").exists() or not path.is_dir():
        return path
    seeds = sorted(p.parent for p in path.glob("seed-*/config.json"))
    if len(seeds) == 1:
        return seeds[0]
    if seeds:
        raise UsageError(f"{path} holds {len(seeds)} runs; give one of them: "
                         + ", ".join(str(p) for p in seeds[:10]) + (" ..." if len(seeds) > 10 else ""))
    return path


def _since_last_evaluation(last, episodes, replayed: float) -> str:
    """Why the stored agent may not score its run's last evaluation on the same seeds: the episode in progress
    at that evaluation ended after it (the budget ended on its last step), and an agent that learns at an
    episode's end (the per-episode schedule) learnt once more; else other versions than the run's."""
    if episodes is not None and len(episodes) and int(episodes["episode"].iloc[-1]) >= int(last["episode"]):
        return (f"; it was taken before the end of the run's last episode ({int(episodes['episode'].iloc[-1])}, at "
                f"step {int(episodes['step'].iloc[-1])}), where an agent that learns at an episode's end (the "
                "per-episode schedule) learnt once more: this is the final agent, not the one evaluated")
    if replayed != float(last["return_mean"]):
        return ("; this agent scores otherwise on the same seeds: the run was made under other package versions "
                "or CPU kernels than these (its segments.json says which), or its files were changed")
    return ""


def run(args) -> int:
    from suite.run.loop import evaluate
    from suite.run.policy import load_agent
    from suite.envs.registry import make_env
    from suite.run.store import UnsafeRunDir, check_run_tree, read_table

    args.run_dir = _seed_directory(args.run_dir)
    if args.episodes is not None and args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0 (gymnasium seeds an episode with a non-negative integer), got {args.seed}")
    if args.fps < 1:
        raise UsageError(f"--fps must be >= 1, got {args.fps}")
    if args.video is not None and args.render:
        raise UsageError("--video and --render human are exclusive: one renders offscreen, the other in a window")
    if args.video is not None and "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"                     # headless MuJoCo; set before gymnasium imports it
    from rich.markup import escape

    from suite.run.checkpoint import CorruptCheckpoint

    try:
        # a link inside the run (videos/eval.mp4 to a file of yours) would have the video written through it
        check_run_tree(args.run_dir.parent, args.run_dir)
        agent, run, spec, scratch = load_agent(args.run_dir)
    except (CorruptCheckpoint, UnsafeRunDir) as error:     # stored data that cannot be trusted: not a usage error
        errors.print(f"[bold red]error:[/] {escape(str(error))}", highlight=False, soft_wrap=True)
        return 1
    evaluations = read_table(args.run_dir, "eval.csv")
    episodes = args.episodes or int(run["eval_episodes"])
    render_mode = "human" if args.render else ("rgb_array" if args.video is not None else None)
    try:
        env = make_env(spec, render_mode=render_mode)
    except Exception as error:  # noqa: BLE001 - no renderer: say so, with what would make one
        raise UsageError(f"{spec.env_id} cannot render ({type(error).__name__}: {error}); {RENDER_ADVICE}") from None
    seeds = None if args.seed is None else [args.seed + e for e in range(episodes)]
    index = len(evaluations) - 1 if evaluations is not None and len(evaluations) else 0
    writer, frames = None, 0
    if args.video is not None:
        path = Path(args.video) if args.video else Path(args.run_dir) / "videos" / "eval.mp4"
        writer = _writer(path, args.fps)

    def on_step(_t: int) -> None:
        nonlocal frames
        try:
            frame = env.render()
        except Exception as error:  # noqa: BLE001 - a renderer that fails on its first frame
            raise UsageError(f"{spec.env_id} cannot render ({type(error).__name__}: {error}); {RENDER_ADVICE}") from None
        if writer is not None and frame is not None:
            writer.append_data(np.asarray(frame))
            frames += 1

    try:
        result = evaluate(agent, env, episodes, int(run["seed"]), index,
                          on_step=on_step if render_mode else None, seeds=seeds)
    finally:
        if writer is not None:
            writer.close()
        env.close()
        scratch.cleanup()
    console.print(f"{spec.env_id} {Path(args.run_dir).parent.name} seed {run['seed']}: {episodes} episode"
                  + ("s" if episodes != 1 else "") + f", return {result['return_mean']:.2f} ± {result['return_std']:.2f} "
                  f"(min {result['return_min']:.2f}, max {result['return_max']:.2f}), mean length "
                  f"{result['length_mean']:.1f}", highlight=False)
    if seeds is None and episodes == int(run["eval_episodes"]) and evaluations is not None and len(evaluations):
        last = evaluations.iloc[-1]
        console.print(f"the run's last evaluation (step {int(last['step'])}, same seeds): {last['return_mean']:.2f}"
                      + _since_last_evaluation(last, read_table(args.run_dir, "episodes.csv"), result["return_mean"]),
                      highlight=False)
    if writer is not None:
        console.print(f"video: {path} ({frames} frames at {args.fps} fps)")
    return 0
