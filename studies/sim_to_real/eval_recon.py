"""Sim-to-real stage ``eval_recon@<design>-<variant>``: Table I's Seen and Full figures on the synthetic test scenes
of the model that ``train@<design>-<variant>`` trained (the renderer-design study's evaluation)."""

from functools import partial

from studies.common import run_study_stage
from studies.renderer_design.eval_recon import ARGUMENTS, main
from studies.sim_to_real.study import STUDY

if __name__ == "__main__":
    run_study_stage("studies.sim_to_real.eval_recon", partial(main, study=STUDY), __doc__, ARGUMENTS)
