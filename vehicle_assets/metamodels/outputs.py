"""The metamodel outputs: where each one's targets come from, and the groups their users need.

Each group is listed once here, in the order its users rely on (a group's order is the order of
its columns, champion versions and joint distributions).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OutputSource:
    """Where an output's targets come from: the run asset and its column."""

    run: str
    column: str
    split: str


OUTPUT_SOURCES: dict[str, OutputSource] = {
    "CL": OutputSource("longitudinal_aero_runs", "CL", "aero"),
    "CDi": OutputSource("longitudinal_aero_runs", "CDi", "aero"),
    "Cm": OutputSource("longitudinal_aero_runs", "Cm", "aero"),
    "CY": OutputSource("lateral_aero_runs", "CY", "aero"),
    "Cl": OutputSource("lateral_aero_runs", "Cl", "aero"),
    "Cn": OutputSource("lateral_aero_runs", "Cn", "aero"),
    "CDf": OutputSource("friction_drag_runs", "CDf", "aero"),
    "thrust": OutputSource("propulsion_runs", "net_thrust_lbf", "propulsion"),
    "sfc": OutputSource("propulsion_runs", "tsfc_per_h", "propulsion"),
    "empty_weight": OutputSource("sizing_runs", "empty_weight_lb", "mass"),
    "fuel_weight": OutputSource("sizing_runs", "fuel_weight_lb", "mass"),
    "gross_weight": OutputSource("sizing_runs", "gross_weight_lb", "mass"),
    "cg_x_ft": OutputSource("sizing_runs", "cg_x_ft", "mass"),
    "Ixx": OutputSource("sizing_runs", "Ixx_slugft2", "mass"),
    "Iyy": OutputSource("sizing_runs", "Iyy_slugft2", "mass"),
    "Izz": OutputSource("sizing_runs", "Izz_slugft2", "mass"),
    "Ixz": OutputSource("sizing_runs", "Ixz_slugft2", "mass"),
}
"""The metamodel outputs: the paper's eleven (CL, CDi, Cm, CY, Cl, Cn, CDf, thrust, sfc,
empty_weight, fuel_weight) plus the mass properties the paper fixed and we estimate."""

ANTISYMMETRIC_INPUTS: tuple[str, ...] = ("beta_deg", "aileron_deg", "rudder_deg", "p_hat", "r_hat")
"""The lateral variables: the lateral coefficients are odd in them and zero in symmetric flight."""

LINEAR_LONGITUDINAL_INPUTS: tuple[str, ...] = ("elevator_deg", "q_hat")
"""The longitudinal variables CL and Cm are close to linear in: the lattice's coefficients at a
case less their value and slopes at elevator = q_hat = 0 times the two leave 0.0026 (CL) and
0.0043 (Cm) mean absolute error on 300 paper-scale cases (elevator +-20 deg), a quarter to half
of the value networks' validation MAE (0.011)."""

SLOPES_AT_ZERO: dict[str, tuple[str, ...]] = {
    **{c: ANTISYMMETRIC_INPUTS for c in ("CY", "Cl", "Cn")},
    **{c: LINEAR_LONGITUDINAL_INPUTS for c in ("CL", "Cm")},
}
"""The inputs whose slopes each output's training set holds (the lattice's, by central
differences in the runs), taken at each case with those inputs set to 0: for the lateral
coefficients the stability and control derivatives in symmetric flight (sideslip, roll and yaw
rate, aileron, rudder: the dutch roll, roll and spiral modes), for CL and Cm their elevator and
pitch-rate derivatives (trim elevator, pitch damping). A structured metamodel's terms."""
BASE_SLOPE_INPUTS: dict[str, tuple[str, ...]] = {c: ("alpha_deg", "mach") for c in ("CL", "Cm")}
"""The inputs whose slopes at SLOPES_AT_ZERO's point CL's and Cm's training sets also hold: the
base term's own slopes (lift-curve slope, pitch stiffness, and the Mach effects the phugoid
depends on), its Sobolev targets where a training policy weights them."""
SLOPE_INPUTS: dict[str, tuple[str, ...]] = {
    o: (*names, *BASE_SLOPE_INPUTS.get(o, ())) for o, names in SLOPES_AT_ZERO.items()
}
"""The inputs whose slopes each output's training set holds (all at SLOPES_AT_ZERO's point)."""
SLOPES_IN_SYMMETRIC_FLIGHT: tuple[str, ...] = ("CY", "Cl", "Cn")
"""Outputs whose slopes are taken at each case's symmetric condition (ANTISYMMETRIC_INPUTS set to
0: the stability derivatives), not at the case itself."""
VALUES_AT_ZERO: tuple[str, ...] = ("CL", "Cm")
"""Outputs whose training sets also hold their value at SLOPES_AT_ZERO's inputs set to 0: the
base term of their structured metamodels (the lateral ones vanish there)."""

OUTPUTS: tuple[str, ...] = tuple(OUTPUT_SOURCES)
"""Every metamodel output: one training set, response surface and network each."""
AERO_OUTPUTS: tuple[str, ...] = tuple(o for o, s in OUTPUT_SOURCES.items() if s.split == "aero")
"""The aerodynamic coefficients (CL, CDi, Cm, CY, Cl, Cn, CDf: vortex lattice and friction drag),
held to the scale profile's aerodynamic R floor."""
MASS_OUTPUTS: tuple[str, ...] = ("gross_weight", "cg_x_ft", "Ixx", "Iyy", "Izz", "Ixz")
"""The outputs that give the parametric vehicle its mass properties."""
PARAMETRIC_VEHICLE_OUTPUTS: tuple[str, ...] = (*AERO_OUTPUTS, "thrust", *MASS_OUTPUTS)
"""The metamodels `dynamics.parametric_vehicle` needs."""
DYNAMICS_OUTPUTS: tuple[str, ...] = (
    "CL",
    "CDi",
    "Cm",
    "CY",
    "Cl",
    "Cn",
    "CDf",
    "thrust",
    "gross_weight",
    "fuel_weight",
    "cg_x_ft",
    "Ixx",
    "Iyy",
    "Izz",
    "Ixz",
)
"""The champions the parametric dynamic model loads: the parametric vehicle's, and fuel weight
for the weight at each flight condition's mission state (`dynamics.analysis`)."""
ERROR_OUTPUTS: tuple[str, ...] = ("CL", "CDi", "CDf", "Cm", "CY", "Cl", "Cn", "thrust")
"""The outputs whose Eq. 3 errors (eps_model + eps_metamodel) enter a study's joint distribution,
in the order of its variables."""
