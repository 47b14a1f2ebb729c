"""How each metamodel output is trained: its algorithm, its epoch budget, its seed, and whether
its networks learn the physics' slopes as well as its values.

The scale profile gives the epoch budget of a run (the paper: 3,000); the policy says which
trainer each output gets and caps the budget of trainers that converge in far fewer epochs.
Two named policies (`TRAINING_PROFILES`): `paper`, the paper's configuration (values only, SCG,
its Nh search), kept so that its NN-against-RSE comparison and figures can be regenerated; and
`dynamic`, the default, whose lateral coefficients are structured metamodels of their
stability and control derivatives (metamodels.structured), fitted by Levenberg-Marquardt.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from vehicle_assets.metamodels.trainers import TRAINING_ALGORITHMS

ALGORITHM_BY_OUTPUT: Mapping[str, str] = MappingProxyType({"thrust": "br", "sfc": "br", "Cm": "lm"})
"""The paper trained the aerodynamic and mass networks by scaled conjugate gradient and the
engine-deck network by Levenberg-Marquardt with Bayesian regularisation ("Propulsion" section).
Cm is the exception: at the paper's 3,000 SCG epochs its validation R stays at 0.9987, below the
0.999 floor, where trainlm reaches 0.9993 in 300 epochs (paper-scale training set, Nh 24)."""
DEFAULT_ALGORITHM = "scg"
EPOCH_LIMIT_BY_ALGORITHM: Mapping[str, int] = MappingProxyType({"lm": 300})
"""trainlm's epoch budget: it converges in tens to hundreds of iterations, and 3,000 of its
Jacobian solves per network would cost the Cm search about 20 minutes."""


@dataclass(frozen=True)
class SearchBudget:
    """An Nh search's grid and counts where a policy overrides the scale profile's."""

    nh_start: int
    nh_step: int
    nh_max: int
    repeats: int
    retrains: int


@dataclass(frozen=True)
class TrainingPolicy:
    """The trainer of each output (`default_algorithm` unless named in `algorithm_by_output`)
    and the most epochs each trainer may run (`epoch_limit_by_algorithm`; unlisted: no cap).

    structured_outputs: outputs trained as structured metamodels (one network per derivative
    term, metamodels.structured), each term by `structured_algorithm` with `structured_search`
    (None: the scale profile's search), the base term of CL and Cm on its alpha and Mach slopes
    too where `structured_base_slope_weight` > 0 (their weight in its loss), over
    `structured_base_search`'s grid (None: the terms' search);
    slope_weight_by_output: outputs whose value networks learn their slopes too
    (derivative-augmented loss, trainers.SlopeTargets), with the slopes' weight in the loss.
    """

    name: str = "paper"
    algorithm_by_output: Mapping[str, str] = field(default_factory=lambda: ALGORITHM_BY_OUTPUT)
    default_algorithm: str = DEFAULT_ALGORITHM
    epoch_limit_by_algorithm: Mapping[str, int] = field(
        default_factory=lambda: EPOCH_LIMIT_BY_ALGORITHM
    )
    structured_outputs: tuple[str, ...] = ()
    structured_algorithm: str = "lm"
    structured_search: SearchBudget | None = None
    structured_base_slope_weight: float = 0.0
    structured_base_search: SearchBudget | None = None
    slope_weight_by_output: Mapping[str, float] = field(default_factory=dict)
    extra_case_variables: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        named = {self.default_algorithm, self.structured_algorithm}
        named |= {*self.algorithm_by_output.values(), *self.epoch_limit_by_algorithm}
        unknown = sorted(named - set(TRAINING_ALGORITHMS))
        if unknown:
            raise ValueError(f"unknown training algorithms {unknown}; known: {TRAINING_ALGORITHMS}")
        both = sorted(set(self.structured_outputs) & set(self.slope_weight_by_output))
        if both:
            raise ValueError(f"outputs {both} cannot be both structured and slope-weighted")

    def structured(self, output: str) -> bool:
        """Whether `output` is trained as a structured metamodel."""
        return output in self.structured_outputs

    def case_extras(self, kind: str) -> tuple[str, ...]:
        """Design variables `kind`'s cases vary beyond the paper's Table 1 columns."""
        return tuple(self.extra_case_variables.get(kind, ()))

    def inputs(self, output: str) -> list[str]:
        """`output`'s network inputs: the paper's, plus its run's extra design variables."""
        from vehicle_assets.design_space import metamodel_inputs
        from vehicle_assets.metamodels.outputs import OUTPUT_SOURCES

        kind = OUTPUT_SOURCES[output].run.removesuffix("_runs")
        return metamodel_inputs(output, self.case_extras(kind))

    def slope_weight(self, output: str) -> float:
        """The weight of `output`'s slopes in its networks' loss (0: values only)."""
        return float(self.slope_weight_by_output.get(output, 0.0))

    def algorithm(self, output: str) -> str:
        """The trainer of `output`'s networks (of each term, for a structured output)."""
        if self.structured(output):
            return self.structured_algorithm
        return self.algorithm_by_output.get(output, self.default_algorithm)

    def epochs(self, output: str, budget: int) -> int:
        """The epochs `output`'s networks train for, given a run's epoch `budget`."""
        limit = self.epoch_limit_by_algorithm.get(self.algorithm(output))
        return budget if limit is None else min(budget, limit)

    @staticmethod
    def seed(output: str) -> int:
        """The seed of `output`'s Nh search: fixed per output name, independent of the run."""
        return zlib.crc32(output.encode()) % 100_000


PAPER_TRAINING_POLICY = TrainingPolicy()
"""The paper's configuration: values only, its trainers (Cm on trainlm), its Nh search."""

DYNAMIC_TRAINING_POLICY = TrainingPolicy(
    name="dynamic",
    structured_outputs=("CY", "Cl", "Cn", "CL", "Cm"),
    structured_search=SearchBudget(nh_start=8, nh_step=8, nh_max=24, repeats=1, retrains=3),
    structured_base_search=SearchBudget(nh_start=8, nh_step=8, nh_max=40, repeats=1, retrains=3),
    extra_case_variables={"lateral_aero": ("vtail_position",)},
)
"""The default: the lateral coefficients as structured metamodels of their stability and control
derivatives (the dutch roll, roll and spiral modes depend on those, not on the values), each
derivative's network by trainlm (300 epochs) over Nh 8, 16, 24 with the paper's stopping rule and
three retrains; the fin's position, which the paper's Table 1 holds fixed in the lateral runs,
varied there and an input of the lateral networks (its arm sets Cn_beta: with it at the baseline,
the paper-scale structured Cn_beta matches the lattice's to about 1 % on fresh cruise designs;
with it varied as Table 1 varies it and unseen, both networks miss by 20-70 % on most designs and
get the sign wrong near neutral directional stability); everything
else as the paper. Measured on the paper-scale training sets: Cn_beta in symmetric flight to R
0.9998 (Nh 16) against 0.994 for the slope of the value network."""

TRAINING_PROFILES: Mapping[str, TrainingPolicy] = MappingProxyType(
    {"paper": PAPER_TRAINING_POLICY, "dynamic": DYNAMIC_TRAINING_POLICY}
)
"""The named training policies a rebuild can choose (orchestration's `training` resource)."""
DEFAULT_TRAINING_PROFILE = "dynamic"


def training_profile(name: str) -> TrainingPolicy:
    """The named training policy; ValueError naming the known ones."""
    if name not in TRAINING_PROFILES:
        raise ValueError(f"training profile {name!r} is not one of {sorted(TRAINING_PROFILES)}")
    return TRAINING_PROFILES[name]
