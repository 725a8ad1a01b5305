"""The study's axes: named renderer designs (dotted param changes) and the variants each is trained for.

Another study of named designs (``studies/sim_to_real``) reads its own params.yaml through the same functions
(``study``)."""

from __future__ import annotations

from typing import Any

from rnr.config import Config, ConfigError
from studies.common import TAGS, study_file, with_changes

STUDY = "renderer_design"


def designs(study: str = STUDY) -> dict[str, dict[str, Any]]:
    """The compared designs of ``studies/<study>/params.yaml``, in ``compare``'s order: name -> dotted param
    changes (a ConfigError if ``designs`` is not a mapping of mappings, ``compare`` names a design it lacks, or
    ``baseline`` is not compared)."""
    own = study_file(study)
    found, compare = own.get("designs"), own.get("compare")
    if not isinstance(found, dict) or not found or not all(v is None or isinstance(v, dict) for v in found.values()):
        raise ConfigError(f"studies/{study}/params.yaml: designs must map names to mappings of dotted param changes")
    if not isinstance(compare, list) or not compare or any(name not in found for name in compare):
        raise ConfigError(f"studies/{study}/params.yaml: compare must list some of the designs {sorted(found)}, "
                          f"got {compare!r}")
    if own.get("baseline") not in compare:
        raise ConfigError(f"studies/{study}/params.yaml: baseline {own.get('baseline')!r} is not compared ({compare})")
    return {str(name): dict(found[name] or {}) for name in compare}


def variants(study: str = STUDY) -> list[str]:
    """``variants`` of the study's params (tags such as ``true_true``; a ConfigError for an unknown one)."""
    found = study_file(study).get("variants")
    if not isinstance(found, list) or not found or any(tag not in TAGS for tag in found):
        raise ConfigError(f"studies/{study}/params.yaml: variants must be a non-empty list of {', '.join(TAGS)}")
    return [str(tag) for tag in found]


def design_config(params: Config, name: str, study: str = STUDY) -> Config:
    """``params`` with design ``name``'s changes (checked as strictly as params.yaml)."""
    found = designs(study)
    if name not in found:
        raise ConfigError(f"unknown design {name!r}; studies/{study}/params.yaml has {sorted(found)}")
    return with_changes(params, found[name])
