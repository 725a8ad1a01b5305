"""Sim-to-real stage ``train@<design>-<variant>``: the renderer-design study's training of one variant with a design
of ``studies/sim_to_real/params.yaml`` (the main ``train_autoencoder`` stage's training; resumes from its
checkpoint)."""

from functools import partial

from studies.common import run_study_stage
from studies.renderer_design.train import ARGUMENTS, main
from studies.sim_to_real.study import STUDY

if __name__ == "__main__":
    run_study_stage("studies.sim_to_real.train", partial(main, study=STUDY), __doc__, ARGUMENTS)
