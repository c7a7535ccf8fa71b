"""Scenario files: TOML parsed with `tomllib`, validated with pydantic v2.

A scenario holds everything that changes between experiments: vehicles
(initial state, role, target), targets, threats, boundary conditions, weights,
mesh and solver settings.  Vehicle and threat-type parameters default to
`models.ucav.parameters` (sources there) and may be overridden per file.

`load_scenario(path)` raises `ScenarioError` whose message names the file,
the field as a dotted path (``vehicles[0].start.v_m_s``) and the allowed range
or the unknown key.  After the schema, `check_scenario` refuses boundary
conditions the model cannot meet (initial state outside the envelope, a point
inside a threat zone, members closer than R_safe, ...).
"""

from __future__ import annotations

import math
import re
import tomllib
import types
import typing
from pathlib import Path
from typing import Annotated, Literal, NamedTuple

import annotated_types
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from . import aero, atmosphere, parameters as P
from .envelope import EnvelopeLimits
from .threats import ThreatSite
from .vehicle import VehicleParams

Name = Annotated[str, Field(min_length=1, max_length=40, pattern=r"^[A-Za-z0-9_\-]+$")]


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names file, field and rule."""

    def __init__(self, source, field, message):
        self.source, self.field, self.problem = str(source), field, message
        super().__init__(f"{source}: {field}: {message}" if field else f"{source}: {message}")


class _Section(BaseModel):
    """Base of every TOML table: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data):
        if isinstance(data, dict):
            unknown = sorted(set(data) - set(cls.model_fields))
            if unknown:
                raise PydanticCustomError(
                    "unknown_key",
                    "unknown key '{key}'; allowed keys: {allowed}",
                    {"key": unknown[0], "allowed": ", ".join(cls.model_fields)},
                )
            for key, value in data.items():
                # pydantic's lax mode would read "2.0" as 2.0: a quoted number is a typo
                if _has_quoted_number(value, cls.model_fields[key].annotation):
                    raise PydanticCustomError(
                        "number_type",
                        "needs a number, got the string '{value}' (remove the quotes)",
                        {"key": key, "value": value},
                    )
        return data


def _numeric(annotation) -> bool:
    return annotation in (int, float) or any(_numeric(a) for a in typing.get_args(annotation) if a is not str)


def _has_quoted_number(value, annotation) -> bool:
    """A string (or a string inside a list) where the field's type allows no string."""
    allows_str = annotation is str or str in typing.get_args(annotation)
    quoted = isinstance(value, str) or (isinstance(value, list) and any(isinstance(v, str) for v in value))
    return quoted and not allows_str and _numeric(annotation)


# ----------------------------------------------------------------------------- vehicles
class InitialState(_Section):
    """State at t0 (paper Table 3 "Beginning"); ranges are paper Table 2."""

    x_km: float
    y_km: float
    z_km: float = Field(ge=0.0, le=P.ALTITUDE_MAX_M / 1e3)
    v_m_s: float = Field(ge=P.SPEED_MIN_M_S, le=P.SPEED_MAX_M_S)
    gamma_deg: float = Field(ge=-89.0, le=89.0)
    psi_deg: float = Field(ge=-180.0, le=180.0)
    m_kg: float = Field(ge=100.0, le=50000.0)
    alpha_deg: float = Field(0.0, ge=-10.0, le=30.0)
    beta_deg: float = Field(0.0, ge=-20.0, le=20.0)
    mu_deg: float = Field(0.0, ge=-60.0, le=60.0)


class Withdrawal(_Section):
    """Position at t_f (paper Table 3 "Withdrawal"); speed and angles are free."""

    x_km: float
    y_km: float
    z_km: float = Field(ge=0.0, le=P.ALTITUDE_MAX_M / 1e3)


class Vehicle(_Section):
    """One formation member; ``target`` makes it an attacker with a release event."""

    name: Name
    role: Literal["leader", "follower"]
    target: Name | None = None
    release_time_s: float | None = Field(None, ge=0.0, le=3600.0)  # t_ic of eq (9)
    start: InitialState
    withdrawal: Withdrawal


class Target(_Section):
    """A ground target (paper §5.1, §5.2.1 (2)); position (x, y, z) in km."""

    name: Name
    position_km: tuple[float, float, float]


class Threat(_Section):
    """One threat site (paper Tables 1 and 4): a type of `threat_types` at (x, y) km on the ground."""

    name: Name
    type: Name
    position_km: tuple[float, float]  # on the ground, z = 0


class ThreatType(_Section):
    """Parameters of one threat type (ref §2.2-2.5; defaults in `parameters.THREAT_TYPES`)."""

    kind: Literal["radar", "sam"]
    zone_radius_km: float = Field(ge=0.1, le=50.0)
    r50_km: float | None = Field(None, ge=0.1, le=50.0)  # radar only
    exponent_c1: float = Field(P.RADAR_EXPONENT_C1, ge=0.5, le=10.0)
    p_max: float = Field(P.SAM_P_MAX, ge=0.0, le=1.0)
    width_km: float = Field(P.SAM_WIDTH_M / 1e3, ge=0.01, le=10.0)
    speed_scale_m_s: float = Field(P.SAM_SPEED_M_S, ge=1.0, le=5000.0)


DEFAULT_THREAT_TYPES = {
    name: {"kind": kind, "zone_radius_km": r / 1e3, **({"r50_km": r50 / 1e3} if r50 else {})}
    for name, (kind, r, r50) in P.THREAT_TYPES.items()
}


# ----------------------------------------------------------------------------- settings
class Mission(_Section):
    """Time frame (t_f free, ref §3.6), release window and gaps (ref §4), initial-guess settings."""

    start_time_s: float = Field(0.0, ge=0.0)
    final_time_s: tuple[float, float] = (60.0, 200.0)  # free t_f bounds, ref §3.6
    final_time_guess_s: float = Field(100.0, ge=1.0)  # paper Table 3 (100 s)
    release_window_s: tuple[float, float] = (20.0, 150.0)  # ref §4
    min_event_gap_s: float = Field(0.05, gt=0.0, le=60.0)  # ref §4 (no zero-length phase)
    cruise_speed_guess_m_s: float = Field(300.0, ge=P.SPEED_MIN_M_S, le=P.SPEED_MAX_M_S)
    guess_over_zones: bool = True  # initial guess climbs over the hemispheres (guess.py)


class Airframe(_Section):
    """Paper Table 2 and the eq (6) limits (values and sources in `parameters`)."""

    wing_area_m2: float = Field(P.WING_AREA_M2, ge=1.0)
    mass_min_kg: float = Field(P.MASS_MIN_KG, ge=100.0)
    fuel_coeff_kg_per_n_s: float = Field(P.FUEL_COEFF_KG_PER_N_S, ge=0.0, le=1e-3)
    thrust_scale: float = Field(P.THRUST_SCALE, ge=0.01, le=3.0)
    sideslip: Literal["coordinated", "free"] = P.SIDESLIP_MODEL  # see parameters
    side_force_slope_per_rad: float = Field(P.SIDE_FORCE_SLOPE_PER_RAD, ge=-5.0, le=0.0)
    sideslip_drag_factor: float = Field(P.SIDESLIP_DRAG_FACTOR, ge=0.0, le=5.0)
    speed_min_m_s: float = Field(P.SPEED_MIN_M_S, ge=10.0)
    speed_max_m_s: float = Field(P.SPEED_MAX_M_S, gt=0.0, le=700.0)
    altitude_max_km: float = Field(P.ALTITUDE_MAX_M / 1e3, gt=0.0, le=12.2)  # fits valid to 12.2 km
    safe_altitude_km: float = Field(P.SAFE_ALTITUDE_M / 1e3, ge=0.0, le=5.0)
    gamma_max_deg: float = Field(89.0, gt=0.0, lt=90.0)
    psi_max_deg: float = Field(360.0, ge=180.0, le=720.0)
    alpha_min_deg: float = Field(-10.0, ge=-30.0, le=0.0)
    alpha_max_deg: float = Field(30.0, gt=0.0, le=40.0)
    beta_max_deg: float = Field(20.0, ge=0.0, le=30.0)
    mu_max_deg: float = Field(60.0, gt=0.0, le=90.0)
    alpha_rate_max_deg_s: float = Field(30.0, ge=0.1)
    beta_rate_max_deg_s: float = Field(10.0, ge=0.1)
    mu_rate_max_deg_s: float = Field(30.0, ge=0.1)
    load_factor_min: float = Field(P.LOAD_FACTOR_MIN, ge=-10.0, le=0.0)
    load_factor_max: float = Field(P.LOAD_FACTOR_MAX, ge=1.0, le=15.0)
    lateral_load_factor_max: float = Field(P.LATERAL_LOAD_FACTOR_MAX, ge=0.01, le=15.0)
    pitch_rate_max_deg_s: float = Field(20.0, ge=0.1)
    roll_rate_max_deg_s: float = Field(30.0, ge=0.1)
    dynamic_pressure_max_kpa: float = Field(P.DYNAMIC_PRESSURE_MAX_PA / 1e3, ge=1.0)
    mach_max: float = Field(P.MACH_MAX, ge=0.1, le=1.8)  # fits valid to Ma 1.8


class Weapon(_Section):
    """Weapon (paper Table 2) and its launch basket (ref §4, chosen by us)."""

    mass_kg: float = Field(P.WEAPON_MASS_KG, ge=0.0, le=5000.0)  # paper Table 2
    speed_m_s: float = Field(P.WEAPON_SPEED_M_S, ge=1.0)  # paper Table 2 (not used by the model)
    range_km: tuple[float, float] = (P.RELEASE_RANGE_MIN_M / 1e3, P.RELEASE_RANGE_MAX_M / 1e3)
    cone_deg: float = Field(math.degrees(P.RELEASE_CONE_RAD), gt=0.0, le=90.0)


class Formation(_Section):
    """R_safe (paper Table 3), an optional extra separation margin and the eq (8) smoothing width."""

    safe_distance_km: float = Field(P.SAFE_DISTANCE_M / 1e3, ge=0.01, le=10.0)  # R_safe, Table 3
    separation_margin_km: float = Field(0.0, ge=0.0, le=1.0)
    collision_width_km: float = Field(P.COLLISION_WIDTH_M / 1e3, ge=0.001, le=1.0)


class ThreatModel(_Section):
    """Margin added to every hemisphere radius (ref §2.4)."""

    zone_margin_km: float = Field(P.ZONE_MARGIN_M / 1e3, ge=0.0, le=5.0)


class Wind(_Section):
    """Uniform wind, (N, E, Up) components; paper gives no values (ref §6: default 0)."""

    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acceleration_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)


class Weights(_Section):
    """omega_1..omega_4 of eq (12) (paper §5.1: 0.25 each, sum 1), T_ref (ref §5) and the
    weight of the control-smoothing term (ours, outside the sum; 0 = the paper's objective)."""

    time: float = Field(P.WEIGHT, ge=0.0, le=1.0)
    threat: float = Field(P.WEIGHT, ge=0.0, le=1.0)
    collision: float = Field(P.WEIGHT, ge=0.0, le=1.0)
    cooperative_time: float = Field(P.WEIGHT, ge=0.0, le=1.0)
    time_scale_s: float = Field(P.OBJECTIVE_TIME_SCALE_S, ge=1.0)
    control_smoothing: float = Field(P.CONTROL_SMOOTHING, ge=0.0, le=1.0)  # not in the paper


class Mesh(_Section):
    """Initial mesh per phase and hp settings (paper §5.1: node range [6, 12])."""

    @model_validator(mode="before")
    @classmethod
    def _broadcast(cls, data):
        if isinstance(data, dict) and isinstance(data.get("intervals"), int):
            data = {**data, "intervals": [data["intervals"]]}
        return data

    # one number for every phase, or one per phase
    intervals: list[Annotated[int, Field(ge=1, le=200)]] = Field([8], min_length=1)
    degree: int = Field(6, ge=1, le=30)  # LGR collocation points per interval
    node_range: tuple[Annotated[int, Field(ge=1, le=30)], Annotated[int, Field(ge=1, le=30)]] = (6, 12)
    tol: float = Field(1e-4, gt=0.0, lt=1.0)
    max_refinements: int = Field(10, ge=0, le=50)


class Solver(_Section):
    """NLP solver and its options, passed through to IPOPT."""

    name: Literal["cyipopt", "ipopt"] = "cyipopt"
    options: dict[str, float | int | str] = {}
    # replace ``options``' entries on the warm-started meshes of an hp run (solve_hp warm_options)
    warm_options: dict[str, float | int | str] = {}
    # how cyipopt's NLP is evaluated (pyomo_ucav.HPConfig.nlp): from the compiled templates,
    # an NL file through ASL, or "auto" (the templates where the model allows them)
    nlp: Literal["auto", "template", "asl", "asl-first"] = "auto"


class AllocationSection(_Section):
    """Who attacks which target (paper section 2): fixed in the file, or by the general control agent.

    ``mode = "auto"``: `allocation.allocate` assigns ``targets`` to the members (straight-line
    flight time plus weighted threat exposure, Hungarian method); the vehicles then name no
    target of their own.  The model flies one release per aircraft, so ``capacity`` is 1.
    """

    mode: Literal["fixed", "auto"] = "fixed"


class ModelSection(_Section):
    """Which model package reads the file (the pyomo-ucav plan protocol, pyomo_ucav/cli.py)."""

    module: Literal["models.ucav"]


class ReleaseEvent(NamedTuple):
    """A weapon release ending one phase: who, at which target, commanded time t_ic."""

    vehicle: str
    target: str
    commanded_time_s: float | None


class Scenario(_Section):
    """A complete experiment (one TOML file)."""

    title: str
    description: str = ""
    model: ModelSection
    mission: Mission = Mission()
    vehicles: list[Vehicle] = Field(min_length=1, max_length=12)
    targets: list[Target] = []
    threats: list[Threat] = []
    threat_types: dict[Name, ThreatType] = {}
    threat_model: ThreatModel = ThreatModel()
    airframe: Airframe = Airframe()
    weapon: Weapon = Weapon()
    formation: Formation = Formation()
    wind: Wind = Wind()
    weights: Weights = Weights()
    mesh: Mesh = Mesh()
    solver: Solver = Solver()
    allocation: AllocationSection = AllocationSection()

    @model_validator(mode="before")
    @classmethod
    def _merge_threat_types(cls, data):
        # a file may override single fields of the default types, or add new types
        if isinstance(data, dict) and isinstance(data.get("threat_types", {}), dict):
            given = data.get("threat_types", {})
            merged = {k: dict(v) for k, v in DEFAULT_THREAT_TYPES.items()}
            for k, v in given.items():
                merged[k] = {**merged.get(k, {}), **v} if isinstance(v, dict) else v
            data = {**data, "threat_types": merged}
        return data

    # -- derived views used by the model, re-check and plots --------------------------
    @property
    def vehicle_names(self):
        """Member names in file order."""
        return [v.name for v in self.vehicles]

    def for_members(self, names):
        """This scenario with only the vehicles ``names`` (one agent's problem, sequential
        planning): their targets, releases and boundary conditions, every threat."""
        unknown = [n for n in names if n not in self.vehicle_names]
        if unknown:
            raise ValueError(f"for_members: no vehicle(s) {unknown} in {self.vehicle_names}")
        keep = [v for v in self.vehicles if v.name in names]
        update = {"vehicles": keep, "title": f"{self.title} [{', '.join(names)}]"}
        if len(self.mesh.intervals) > 1:  # per-phase intervals: a phase of the subset spans
            joint = self.intervals_per_phase()  # the joint phases between its own releases
            ends = [e + 1 for e, ev in enumerate(self.release_events()) if ev.vehicle in names]
            spans = zip([0] + ends, ends + [len(joint)])
            update["mesh"] = self.mesh.model_copy(update={"intervals": [sum(joint[a:b]) for a, b in spans]})
        return self.model_copy(update=update)

    def vehicle(self, name):
        """The `Vehicle` called ``name``."""
        return next(v for v in self.vehicles if v.name == name)

    def target(self, name):
        """The `Target` called ``name``."""
        return next(t for t in self.targets if t.name == name)

    def release_events(self):
        """Releases in the a-priori phase order: by commanded time, then file order (ref §4)."""
        attackers = [(i, v) for i, v in enumerate(self.vehicles) if v.target]
        attackers.sort(key=lambda iv: (iv[1].release_time_s if iv[1].release_time_s is not None else math.inf, iv[0]))
        return [ReleaseEvent(v.name, v.target, v.release_time_s) for _, v in attackers]

    def threat_sites(self):
        """Threats as `threats.ThreatSite` objects in SI units."""
        return [self.threat_site(t.name, t.type, t.position_km) for t in self.threats]

    def threat_site(self, name, type_name, position_km):
        """A threat of type ``type_name`` (of ``threat_types``) at ``position_km`` (x, y) as a
        `threats.ThreatSite` in SI units (a file's threat, or one that pops up online)."""
        tt = self.threat_types[type_name]
        return ThreatSite(
            name=name,
            kind=tt.kind,
            x=1e3 * position_km[0],
            y=1e3 * position_km[1],
            zone_radius=1e3 * tt.zone_radius_km,
            r50=1e3 * tt.r50_km if tt.r50_km else None,
            exponent=tt.exponent_c1,
            p_max=tt.p_max,
            width=1e3 * tt.width_km,
            speed_scale=tt.speed_scale_m_s,
        )

    def vehicle_params(self):
        """`vehicle.VehicleParams` (equations of motion constants) from ``airframe``."""
        a = self.airframe
        return VehicleParams(
            wing_area=a.wing_area_m2,
            fuel_coeff=a.fuel_coeff_kg_per_n_s,
            thrust_scale=a.thrust_scale,
            side_force_slope=a.side_force_slope_per_rad,
            sideslip_drag_factor=a.sideslip_drag_factor,
        )

    def envelope_limits(self):
        """`envelope.EnvelopeLimits` (eq 6 coupled limits, SI) from ``airframe``."""
        a = self.airframe
        return EnvelopeLimits(
            load_factor_max=a.load_factor_max,
            load_factor_min=a.load_factor_min,
            lateral_load_factor_max=a.lateral_load_factor_max,
            pitch_rate_max=math.radians(a.pitch_rate_max_deg_s),
            roll_rate_max=math.radians(a.roll_rate_max_deg_s),
            dynamic_pressure_max=1e3 * a.dynamic_pressure_max_kpa,
            mach_max=a.mach_max,
        )

    def intervals_per_phase(self):
        """Mesh intervals of every phase (``mesh.intervals`` broadcast when it has one entry)."""
        n, k = len(self.release_events()) + 1, self.mesh.intervals
        return list(k) * n if len(k) == 1 else list(k)


# ----------------------------------------------------------------------------- loading
def read_toml(path):
    """The parsed TOML file at ``path``; `ScenarioError` if unreadable or not TOML."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not valid TOML: {exc}") from None


def load_scenario(path):
    """Read, validate and check a scenario TOML file; raise `ScenarioError` if unusable."""
    return scenario_from_dict(read_toml(path), source=Path(path))


def scenario_from_dict(data, source="<dict>"):
    """Validate a parsed TOML document (a dict) into a `Scenario`; see `load_scenario`."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field, message = describe_error(err, Scenario)
        if len(exc.errors()) > 1:
            message += f" (and {len(exc.errors()) - 1} more error(s))"
        raise ScenarioError(source, field, message) from None
    if scenario.allocation.mode == "auto":
        scenario = _allocated(scenario, source)
    check_scenario(scenario, source)
    return scenario


def _allocated(s, source):
    """``s`` with the targets assigned by the general control agent (`allocation.allocate`)."""
    from .allocation import allocate

    for k, v in enumerate(s.vehicles):
        for key in ("target", "release_time_s"):
            if getattr(v, key) is not None:
                _fail(
                    source,
                    f"vehicles[{k}].{key}",
                    'allocation.mode = "auto" assigns the targets: remove it, or set allocation.mode = "fixed"',
                )
    if len(s.targets) > len(s.vehicles):
        _fail(
            source,
            "targets",
            out_of_range(
                len(s.targets), f'at most one target per aircraft ({len(s.vehicles)}) with allocation.mode = "auto"'
            ),
        )
    _check_names(s, source)  # the allocation reads targets and threats by name
    a = allocate(s)
    vehicles = [v.model_copy(update={"target": (a.targets[v.name] or (None,))[0]}) for v in s.vehicles]
    return s.model_copy(update={"vehicles": vehicles})


def _dotted(loc):
    out = ""
    for key in loc:
        key = key if isinstance(key, int) or key else '""'  # an empty TOML key, quoted
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else str(key))
    return out


_BOUND_TEXT = (
    (annotated_types.Ge, ">=", "ge"),
    (annotated_types.Gt, ">", "gt"),
    (annotated_types.Le, "<=", "le"),
    (annotated_types.Lt, "<", "lt"),
)


def _field_info(loc, root):
    """FieldInfo of the field at ``loc`` (walking the schema from the model class ``root``), or None."""
    ann, info = root, None
    for key in loc:
        while typing.get_origin(ann) in (typing.Union, types.UnionType):
            ann = next(a for a in typing.get_args(ann) if a is not type(None))
        if typing.get_origin(ann) is Annotated:
            ann = typing.get_args(ann)[0]
        if isinstance(key, str) and isinstance(ann, type) and issubclass(ann, BaseModel):
            info = ann.model_fields.get(key)
            if info is None:
                return None
            ann = info.annotation
        elif typing.get_origin(ann) in (list, tuple) and isinstance(key, int):
            args = typing.get_args(ann)
            ann = args[0] if typing.get_origin(ann) is list else args[min(key, len(args) - 1)]
            if typing.get_origin(ann) is Annotated:
                info = typing.get_args(ann)[1]
        elif typing.get_origin(ann) is dict:
            ann = typing.get_args(ann)[1]
        else:
            return info
    return info


def _allowed_range(loc, root):
    info = _field_info(loc, root)
    metadata = getattr(info, "metadata", []) if info is not None else []
    parts = []
    for item in metadata:
        for cls, sym, attr in _BOUND_TEXT:
            if isinstance(item, cls):
                name = next((k for k in reversed(loc) if isinstance(k, str)), "value")
                parts.append(f"{name} {sym} {getattr(item, attr)}")
    return " and ".join(parts)


# pydantic adds the member type of a union to the location ("float", "constrained-int", ...)
_UNION_TAG = re.compile(r"^(int|float|str|bool|none|constrained-\w+|(list|dict|tuple)\[.*\])$")


def describe_error(err, root):
    """(dotted field, message) for one pydantic error of the schema ``root`` (a model class).

    One wording for every file the package reads: unknown keys list the allowed
    ones, a range error says ``value V is out of range; allowed: RULE``.
    """
    loc = tuple(k for k in err["loc"] if not (isinstance(k, str) and _UNION_TAG.match(k)))
    kind = err["type"]
    if kind in ("unknown_key", "number_type"):  # raised by _Section for one of its keys
        return _dotted(loc + (err["ctx"]["key"],)), err["msg"]
    if kind == "missing":
        return _dotted(loc), "required field is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        allowed = _allowed_range(loc, root)
        return _dotted(loc), out_of_range(err["input"], allowed or err["msg"])
    return _dotted(loc), f"{err['msg']} (got {err.get('input')!r})"


def out_of_range(value, allowed):
    """The one wording of a range error: ``value V is out of range; allowed: RULE``."""
    return f"value {value!r} is out of range; allowed: {allowed}"


# ----------------------------------------------------------------------------- checks
def _fail(source, field, message):
    raise ScenarioError(source, field, message)


def check_scenario(s, source="<scenario>"):
    """Refuse scenarios the model cannot meet; raise `ScenarioError` naming the field."""
    _check_names(s, source)
    _check_ranges(s, source)
    _check_envelope(s, source)
    _check_threat_clearance(s, source)
    _check_separation(s, source)


def _check_names(s, source):
    for key, items in (("vehicles", s.vehicles), ("targets", s.targets), ("threats", s.threats)):
        seen = set()
        for k, item in enumerate(items):
            if item.name in seen:
                _fail(source, f"{key}[{k}].name", f"duplicate name {item.name!r}")
            seen.add(item.name)
    leaders = [v.name for v in s.vehicles if v.role == "leader"]
    if len(leaders) != 1:
        _fail(source, "vehicles", f"exactly one vehicle must have role = 'leader' (found {leaders})")
    targets = {t.name for t in s.targets}
    for k, v in enumerate(s.vehicles):
        if v.target is not None and v.target not in targets:
            _fail(source, f"vehicles[{k}].target", f"unknown target {v.target!r}; known: {sorted(targets)}")
        if v.release_time_s is not None and v.target is None:
            _fail(source, f"vehicles[{k}].release_time_s", "needs a target")
    for k, t in enumerate(s.threats):
        if t.type not in s.threat_types:
            _fail(source, f"threats[{k}].type", f"unknown threat type {t.type!r}; known: {sorted(s.threat_types)}")
    for name, tt in s.threat_types.items():
        if tt.kind == "radar" and tt.r50_km is None:
            _fail(source, f"threat_types.{name}.r50_km", "a radar type needs r50_km")


def _check_pair(source, field, pair, strictly=True):
    lo, hi = pair
    if not (lo < hi if strictly else lo <= hi):
        _fail(source, field, out_of_range([lo, hi], "lower bound " + ("<" if strictly else "<=") + " upper bound"))


def _check_ranges(s, source):
    m = s.mission
    _check_pair(source, "mission.final_time_s", m.final_time_s)
    _check_pair(source, "mission.release_window_s", m.release_window_s)
    if not m.final_time_s[0] <= m.final_time_guess_s <= m.final_time_s[1]:
        _fail(
            source,
            "mission.final_time_guess_s",
            out_of_range(m.final_time_guess_s, f"inside mission.final_time_s {list(m.final_time_s)}"),
        )
    _check_pair(source, "weapon.range_km", s.weapon.range_km)
    _check_pair(source, "mesh.node_range", s.mesh.node_range, strictly=False)
    lo, hi = s.mesh.node_range
    if not lo <= s.mesh.degree <= hi:
        _fail(source, "mesh.degree", out_of_range(s.mesh.degree, f"inside mesh.node_range [{lo}, {hi}]"))
    n_phases = len(s.release_events()) + 1
    if len(s.mesh.intervals) not in (1, n_phases):
        _fail(source, "mesh.intervals", f"needs one entry per phase ({n_phases} phases), got {len(s.mesh.intervals)}")
    a = s.airframe
    _check_pair(source, "airframe.speed_min_m_s", (a.speed_min_m_s, a.speed_max_m_s))
    _check_pair(source, "airframe.safe_altitude_km", (a.safe_altitude_km, a.altitude_max_km))
    w = s.weights
    total = w.time + w.threat + w.collision + w.cooperative_time
    if abs(total - 1.0) > 1e-9:
        _fail(source, "weights", f"omega_1..omega_4 must sum to 1 (eq 12), they sum to {total:g}")


def _check_envelope(s, source):
    a, lim = s.airframe, s.envelope_limits()
    for k, v in enumerate(s.vehicles):
        st, f = v.start, f"vehicles[{k}].start"
        h, speed = 1e3 * st.z_km, st.v_m_s
        checks = [
            (
                "z_km",
                a.safe_altitude_km <= st.z_km <= a.altitude_max_km,
                f"altitude {st.z_km} km outside [H_safe, h_max] = [{a.safe_altitude_km}, {a.altitude_max_km}] km",
            ),
            (
                "v_m_s",
                a.speed_min_m_s <= speed <= a.speed_max_m_s,
                f"speed {speed} m/s outside airframe [{a.speed_min_m_s}, {a.speed_max_m_s}] m/s",
            ),
            ("gamma_deg", abs(st.gamma_deg) <= a.gamma_max_deg, f"|gamma| > {a.gamma_max_deg} deg"),
            (
                "alpha_deg",
                a.alpha_min_deg <= st.alpha_deg <= a.alpha_max_deg,
                f"alpha outside [{a.alpha_min_deg}, {a.alpha_max_deg}] deg",
            ),
            ("beta_deg", abs(st.beta_deg) <= a.beta_max_deg, f"|beta| > {a.beta_max_deg} deg"),
            (
                "beta_deg",
                a.sideslip == "free" or st.beta_deg == 0.0,
                'coordinated flight (airframe.sideslip = "coordinated") holds beta = 0 deg; '
                'set airframe.sideslip = "free" for a sideslipping start',
            ),
            ("mu_deg", abs(st.mu_deg) <= a.mu_max_deg, f"|mu| > {a.mu_max_deg} deg"),
        ]
        mach = float(atmosphere.mach(speed, h))
        qbar = float(atmosphere.dynamic_pressure(speed, h))
        cl = float(aero.lift_coefficient(math.radians(st.alpha_deg), mach))
        checks += [
            ("v_m_s", mach <= lim.mach_max, f"Mach {mach:.3f} above Ma_max {lim.mach_max}"),
            (
                "v_m_s",
                qbar <= lim.dynamic_pressure_max,
                f"dynamic pressure {qbar / 1e3:.1f} kPa above q_max {lim.dynamic_pressure_max / 1e3:g} kPa",
            ),
            ("alpha_deg", cl <= float(aero.max_lift_coefficient(mach)), f"C_L {cl:.2f} above C_L,max"),
        ]
        weapon = s.weapon.mass_kg if v.target else 0.0
        checks.append(
            (
                "m_kg",
                st.m_kg - weapon >= a.mass_min_kg,
                f"mass {st.m_kg} kg minus weapon {weapon} kg is below m_min {a.mass_min_kg} kg",
            )
        )
        for key, ok, message in checks:
            if not ok:
                _fail(source, f"{f}.{key}", f"initial state outside the flight envelope: {message}")
        wd = v.withdrawal
        if not a.safe_altitude_km <= wd.z_km <= a.altitude_max_km:
            _fail(
                source,
                f"vehicles[{k}].withdrawal.z_km",
                f"altitude {wd.z_km} km outside [H_safe, h_max] = [{a.safe_altitude_km}, {a.altitude_max_km}] km",
            )


def _check_threat_clearance(s, source):
    margin = s.threat_model.zone_margin_km
    points = []
    for k, v in enumerate(s.vehicles):
        points.append((f"vehicles[{k}].start", (v.start.x_km, v.start.y_km, v.start.z_km)))
        points.append((f"vehicles[{k}].withdrawal", (v.withdrawal.x_km, v.withdrawal.y_km, v.withdrawal.z_km)))
    for k, t in enumerate(s.targets):
        # a ground target inside a hemisphere cannot be attacked from outside it
        points.append((f"targets[{k}].position_km", (t.position_km[0], t.position_km[1], 0.0)))
    for field, p in points:
        for t in s.threats:
            r = s.threat_types[t.type].zone_radius_km + margin
            d = math.dist(p, (t.position_km[0], t.position_km[1], 0.0))
            if d < r:
                _fail(
                    source,
                    field,
                    f"point {p} km lies inside the zone of {t.name} ({t.type}): "
                    f"distance {d:.3f} km < R_zone + margin = {r:.3f} km",
                )


def _check_separation(s, source):
    r_safe = s.formation.safe_distance_km + s.formation.separation_margin_km
    for which in ("start", "withdrawal"):
        pts = [(k, getattr(v, which)) for k, v in enumerate(s.vehicles)]
        for a, pa in pts:
            for b, pb in pts:
                if a < b:
                    d = math.dist((pa.x_km, pa.y_km, pa.z_km), (pb.x_km, pb.y_km, pb.z_km))
                    if d < r_safe:
                        _fail(
                            source,
                            f"vehicles[{b}].{which}",
                            f"{d:.3f} km from vehicles[{a}], closer than R_safe = {r_safe} km",
                        )
