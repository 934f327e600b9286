"""A checkpoint to ship: a run's latest step with its Adam moments reset, about 4 MB instead of 11.

    python scripts/slim_checkpoint.py SRC_CHECKPOINTS DST_CHECKPOINTS
    python scripts/slim_checkpoint.py /tmp/runs/s2/checkpoints checkpoints/s2

Of the 11.2 MB a step of `configs/se.py`'s networks holds, 7.0 MB are the optimizer's first and
second moments (actor, critic, RND predictor). Every GPU call copies the repository, within the
device's 64 MiB, so four full checkpoints (the generalist and three specialists) beside the wheels
do not fit. The slim step keeps everything else as saved (actor, critic, RND target and predictor,
observation normalizer, adaptive learning rate, iteration, curriculum bands and baselines) and
replaces the optimizer state with a fresh one, `optax`'s init: zeros, which orbax compresses to
nearly nothing. Evaluation, `run_specialist.py --init` and a resume all read it as they read a
full step. Training from it starts Adam afresh: its first updates move every weight by about the
learning rate whatever its gradient (the saved adaptive rate, not the config's; why that matters,
`agents.runner.initial_state_from`). So slim only end products, the shipped specialists; the
generalist that specialists are finetuned from stays whole. The step's meta says so
(`optimizer_reset`), and the runner's log repeats it when it starts from such a step.

DST must not hold that step already: nothing saved is overwritten.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import evaluate  # noqa: E402
from agents import checkpoint  # noqa: E402


def slim(source: str, destination: str) -> int:
    """Writes `source`'s latest step to `destination` with a fresh optimizer state; returns the
    step."""
    _, trainer, restored, step, meta = evaluate.load_checkpoint(source)
    mngr = checkpoint.manager(destination)
    if step in mngr.all_steps():
        raise FileExistsError(f"{destination} already holds step {step}; remove it first or "
                              "choose another destination")
    training = restored["training"]
    fresh = trainer.optimizer.init((training.policy_params, training.value_params,
                                    training.rnd_predictor_params))
    restored = dict(restored, training=training.replace(optimizer_state=fresh))
    checkpoint.save(mngr, step, restored, dict(meta, optimizer_reset=True), wait=True)
    return step


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("source", help="a run's checkpoint directory (its latest step is used)")
    parser.add_argument("destination", help="the checkpoint directory to write the slim step to")
    args = parser.parse_args(argv)
    step = slim(args.source, args.destination)
    size = sum(f.stat().st_size for f in (pathlib.Path(args.destination) / str(step)).rglob("*")
               if f.is_file())
    print(f"step {step} of {args.source} -> {args.destination}/{step} ({size / 1e6:.1f} MB), "
          "optimizer state reset")


if __name__ == "__main__":
    main()
