"""Stage 2 of the paper: finetune a specialist from the generalist on a harder terrain.

    python run_specialist.py --config configs/bb.py --init checkpoints/generalist [--workdir DIR]
    python run_specialist.py --config configs/s2.py                 # from scratch (the comparison)

`--init` takes a run's checkpoint directory (its latest step is used). The generalist's actor,
critic, observation normalizer, RND networks, Adam moments and adaptive learning rate are restored;
the iteration counter starts at 0 (see agents/runner.py). Observation and action sizes and network
sizes must match the config: otherwise the run stops before training and says what differs. The one
exception is the RND predictor: with other `--config.rnd.predictor_hidden_sizes` the run starts a
fresh predictor (and says so) and keeps the rest. The run
then trains, logs, checkpoints and resumes exactly like run_generalist.py, on every visible GPU
unless `--config.parallel.num_devices=N` says otherwise.
"""

from absl import app, flags
from ml_collections import config_flags

from agents import runner

_CONFIG = config_flags.DEFINE_config_file("config", None, "specialist config (configs/s2.py, "
                                          "configs/bb.py, configs/sb.py)", lock_config=True)
_INIT = flags.DEFINE_string("init", None, "checkpoint directory of the generalist run")
_WORKDIR = flags.DEFINE_string("workdir", None, "run directory (default runs/<terrain>)")
flags.mark_flag_as_required("config")


def main(argv):
    del argv
    config = _CONFIG.value
    runner.run(config, _WORKDIR.value or f"runs/{config.env.terrain.name}", init=_INIT.value)


if __name__ == "__main__":
    app.run(main)
