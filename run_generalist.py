"""Stage 1 of the paper: train the generalist policy on Stones-Everywhere.

    python run_generalist.py --config configs/se.py [--config.ppo.num_envs=8192 ...] [--workdir DIR]
    python run_generalist.py --config configs/se.py:tiny          # a few iterations on a CPU
    python run_generalist.py --config configs/se.py:no_curiosity  # an ablation

The method, as the run performs it:
  - the task is navigation: reach a target position and heading by the episode's end (envs/);
  - exploration: the relaxed terrain curriculum, whose "random actions" baseline is measured per
    level before training; RND curiosity on state-action pairs; 4x left-right / front-back symmetry
    augmentation of every minibatch (agents/);
  - PPO with the paper's settings: 4096 robots, 48 steps per iteration, MLPs (512, 256, 128).
Progress is printed every iteration; checkpoints go to DIR/checkpoints and the run resumes from the
latest one when restarted with the same DIR. It trains on every visible GPU (the envs split over
them); `--config.parallel.num_devices=N` limits that, `--config.parallel.distributed=True` joins
several hosts (README, "Several GPUs").
"""

from absl import app, flags
from ml_collections import config_flags

from agents import runner

_CONFIG = config_flags.DEFINE_config_file("config", "configs/se.py", "experiment config",
                                          lock_config=True)
_WORKDIR = flags.DEFINE_string("workdir", None, "run directory (default runs/generalist)")


def main(argv):
    del argv
    runner.run(_CONFIG.value, _WORKDIR.value or "runs/generalist")


if __name__ == "__main__":
    app.run(main)
