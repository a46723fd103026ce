"""The registry of plug-in kinds: scenario names to factories.

A scenario names a part by a registered name (``dynamic``), by an import path
(``"my_pkg.detect:ThermalDetector"``) or by an entry point of the group ``encircle.<kind>``
(``[project.entry-points."encircle.detector"] thermal = "my_pkg.detect:ThermalDetector"``),
with its parameters beside the name::

    detector: {type: "my_pkg.detect:ThermalDetector", threshold_c: 4.0}

A factory (usually a class) is called with the context keywords the engine provides for its
kind (see ``contracts.py``; only the ones its signature names are passed) and its parameters.
Parameters are validated when the scenario loads: by the factory's ``Config`` (a pydantic
model) when it has one, by the factory itself when it is a pydantic model, otherwise against
its signature. Errors name the field and what was expected.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from encircle import contracts
from encircle.errors import PluginError


class PluginSpec(BaseModel):
    """A part named in a scenario: ``type`` and the part's own parameters beside it."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    type: str = Field(
        min_length=1,
        description="a registered name, an entry point of group encircle.<kind>, or an import "
        "path 'module:attribute'; the other keys are the part's parameters",
    )

    @property
    def params(self) -> dict[str, Any]:
        return dict(self.model_extra or {})


@dataclass
class Kind:
    """One kind of part: its contract and the built-in implementations (import paths)."""

    name: str
    contract: type
    context: tuple[str, ...]
    builtins: dict[str, str] = field(default_factory=dict)
    added: dict[str, Callable[..., Any]] = field(default_factory=dict)

    @property
    def group(self) -> str:
        return f"encircle.{self.name}"


KINDS: dict[str, Kind] = {
    "vessel_model": Kind(
        "vessel_model",
        contracts.VesselModel,
        ("state", "limits", "physics_dt", "params"),
        {
            "kinematic": "encircle.vehicles.asv:ASVKinematic",
            "dynamic": "encircle.vehicles.asv:MedusaDynamic",
        },
    ),
    "aircraft_model": Kind(
        "aircraft_model",
        contracts.AircraftModel,
        ("state", "params"),
        {"px4_lag": "encircle.vehicles.quadrotor:Quadrotor"},
    ),
    "vessel_guidance": Kind(
        "vessel_guidance",
        contracts.VesselGuidance,
        ("path", "speed_profile", "gains", "gamma0"),
        {"lyapunov": "encircle.control.asv_path_following:ASVPathFollowing"},
    ),
    "aircraft_guidance": Kind(
        "aircraft_guidance",
        contracts.AircraftGuidance,
        ("path", "speed_profile", "gains", "observer_gains", "gamma0"),
        {"lyapunov": "encircle.control.quadrotor_path_following:QuadrotorPathFollowing"},
    ),
    "detector": Kind(
        "detector",
        contracts.Detector,
        (),
        {"red_hsv_canny": "encircle.perception.detection:RedThresholdCanny"},
    ),
    "spill_model": Kind(
        "spill_model",
        contracts.SpillModel,
        ("outline", "config", "current", "wind"),
        {
            "lagrangian": "encircle.world.boundary_spill:LagrangianSpill",
            "advection_diffusion": "encircle.world.spill:SpillField",
        },
    ),
    "mission": Kind(
        "mission",
        contracts.Mission,
        ("scenario", "environment", "seed"),
        {
            "follow": "encircle.missions.follow:FollowMission",
            "encircle": "encircle.missions.encircle:EncirclingMission",
        },
    ),
}


def _kind(kind: str) -> Kind:
    if kind not in KINDS:
        raise PluginError(f"unknown plug-in kind {kind!r} (kinds: {', '.join(KINDS)})")
    return KINDS[kind]


def register(kind: str, name: str, factory: Callable[..., Any]) -> None:
    """Register ``factory`` under ``name`` for ``kind`` (for code that builds scenarios)."""
    _kind(kind).added[name] = factory


def _import(path: str, where: str) -> Any:
    """``module:attribute`` or ``path/to/file.py:attribute``."""
    module_name, _, attr = path.rpartition(":")
    if not module_name or not attr:
        raise PluginError(f"{where}: {path!r} is not 'module:attribute' or 'file.py:attribute'")
    if module_name.endswith(".py"):
        module = _import_file(module_name, where)
    else:
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise PluginError(f"{where}: cannot import {module_name!r} ({exc})") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PluginError(f"{where}: {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def _import_file(file: str, where: str) -> Any:
    """A plug-in module given by its file (relative paths: to the scenario file, see loading)."""
    import hashlib
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(file)
    if not path.is_file():
        raise PluginError(f"{where}: no such plug-in file {file!r}")
    name = (
        f"encircle_plugin_{path.stem}_{hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:8]}"
    )
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{where}: cannot load {file!r} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's module failed to import: their input
        del sys.modules[name]
        raise PluginError(
            f"{where}: {file!r} failed to import ({type(exc).__name__}: {exc})"
        ) from None
    return module


def names(kind: str) -> list[str]:
    """Registered names of a kind: built-in, added, and installed entry points."""
    k = _kind(kind)
    eps = [ep.name for ep in entry_points(group=k.group)]
    return list(dict.fromkeys([*k.builtins, *k.added, *eps]))


def resolve(kind: str, name: str, where: str | None = None) -> Callable[..., Any]:
    """The factory a scenario means by ``name``: registered, entry point, or import path."""
    k = _kind(kind)
    where = where or kind
    if name in k.added:
        return k.added[name]
    if name in k.builtins:
        return _import(k.builtins[name], where)
    for ep in entry_points(group=k.group):
        if ep.name == name:
            try:
                return ep.load()
            except Exception as exc:  # a broken installed plug-in is the user's input
                raise PluginError(f"{where}: entry point {name!r} failed to load ({exc})") from None
    if ":" in name:
        return _import(name, where)
    raise PluginError(
        f"{where}: {name!r} is not a known {kind.replace('_', ' ')} (known: "
        f"{', '.join(names(kind))}; or give an import path 'module:attribute')"
    )


def _param_model(factory: Any) -> type[BaseModel] | None:
    config = getattr(factory, "Config", None)
    if isinstance(config, type) and issubclass(config, BaseModel):
        return config
    if isinstance(factory, type) and issubclass(factory, BaseModel):
        return factory
    return None


def _accepted(factory: Any) -> tuple[set[str], bool]:
    """Keyword names ``factory`` accepts, and whether it takes ``**kwargs``."""
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return set(), True
    params = sig.parameters.values()
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params)
    return {p.name for p in params if p.kind is not inspect.Parameter.VAR_POSITIONAL}, var_kw


def check_params(kind: str, factory: Any, params: dict[str, Any], where: str) -> dict[str, Any]:
    """Validated parameters (complete for a pydantic ``Config``), or a PluginError."""
    model = _param_model(factory)
    if model is not None:
        try:
            return model.model_validate(params).model_dump()
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = ".".join(str(p) for p in err["loc"])
            raise PluginError(f"{where}.{loc}: {err['msg'].lower()}") from None
    accepted, var_kw = _accepted(factory)
    context = set(_kind(kind).context)
    unknown = [p for p in params if (p not in accepted and not var_kw) or p in context]
    if unknown:
        known = sorted(accepted - context)
        raise PluginError(
            f"{where}.{unknown[0]}: is not a parameter of {getattr(factory, '__name__', factory)}"
            f" (parameters: {', '.join(known) or 'none'})"
        )
    return dict(params)


def _protocol_members(contract: type) -> list[str]:
    attrs = getattr(contract, "__protocol_attrs__", None)
    if attrs is None:  # Python < 3.12
        import typing

        attrs = typing._get_protocol_attrs(contract)  # type: ignore[attr-defined]
    return sorted(attrs)


def check_contract(kind: str, factory: Any, where: str) -> None:
    """A class must define every member its contract names (a function is checked when built)."""
    if not isinstance(factory, type):
        return
    contract = _kind(kind).contract
    members = [m for m in _protocol_members(contract) if callable(getattr(contract, m, None))]
    missing = [m for m in members if not callable(getattr(factory, m, None))]
    if missing:
        raise PluginError(
            f"{where}: {factory.__name__} does not meet the {kind} contract (missing: "
            f"{', '.join(missing)})"
        )


def validate(kind: str, spec: PluginSpec, where: str) -> PluginSpec:
    """Resolve, check the contract and the parameters; the spec with its parameters complete."""
    factory = resolve(kind, spec.type, where)
    check_contract(kind, factory, where)
    params = check_params(kind, factory, spec.params, where)
    return PluginSpec(type=spec.type, **params)


def build(kind: str, spec: PluginSpec | str, where: str | None = None, **context: Any) -> Any:
    """Build the part ``spec`` names, passing the context keywords its factory accepts."""
    spec = PluginSpec(type=spec) if isinstance(spec, str) else spec
    where = where or kind
    factory = resolve(kind, spec.type, where)
    params = check_params(kind, factory, spec.params, where)
    model = _param_model(factory)
    if model is factory:  # a pydantic model is its own configuration
        return model.model_validate(params)
    accepted, var_kw = _accepted(factory)
    given = {k: v for k, v in context.items() if var_kw or k in accepted}
    part = factory(**given, **params)
    contract = _kind(kind).contract
    if not isinstance(part, contract):
        raise PluginError(f"{where}: {spec.type!r} built a {type(part).__name__}, not a {kind}")
    return part
