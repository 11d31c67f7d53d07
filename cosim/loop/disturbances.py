"""The optional components of the loop: wind, sensors, motors. Which are on, and what they set.

docs/design.md section 10.

All are off by default: the loop is then docs/design.md section 1's, to the bit. Each one on is a component
(:data:`COMPONENTS`: its name in the system and its FMU) that :func:`cosim.loop.systems.insert` wires in
around the plant, with the parameter values of :data:`PRESETS` on top of the FMU's identity defaults
(``--set`` and a system file's ``"parameters"`` come after them and win). The presets are the cases of
docs/disturbances.md, made for Sec V.A (forward flight at 4.9 m/s from 3.75 s to 23.7 s, at 2 m); the
reasons for each number are given there.

On the command line: ``--wind steady|gust|dryden``, ``--sensors``, ``--motors``; in a system file:
``"disturbances": {"wind": "dryden", "sensors": true, "motors": true}`` (:meth:`Disturbances.from_json`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmus.common.ports import Value

from ..core.errors import SystemDescriptionError

WIND, SENSORS, MOTORS = "wind", "sensors", "motors"

#: Component name -> FMU of each optional component.
COMPONENTS: dict[str, str] = {WIND: "Wind.fmu", SENSORS: "Sensors.fmu", MOTORS: "Motors.fmu"}

WIND_MODES = ("steady", "gust", "dryden")

#: Sec V.A's vehicle (Table 1): m g [N], the weight.
_WEIGHT = 2.0 * 9.81

#: What each option sets (variable -> value, on the component of the same name); docs/disturbances.md.
PRESETS: dict[str, dict[str, Value]] = {
    # a 2 m/s head wind against the forward flight along +X (the air moves towards -X)
    "wind steady": {"steady_x": -2.0},
    # a downward 1-cosine pulse of 3 m/s (~2 sigma_w of moderate turbulence), built up over 1 s (4.9 m of
    # flight), in the middle of the forward flight of Sec V.A
    "wind gust": {
        "gust_amplitude": 3.0,
        "gust_direction": math.pi / 2,
        "gust_start": 12.0,
        "gust_duration": 1.0,
        "gust_shape": "pulse",
    },
    # light Dryden turbulence (W20 = 15 kt) at the FMU's default 2 m and V = 5 m/s
    "wind dryden": {"W20": 7.72},
    # white noise of an RTK-GNSS / MEMS-IMU state estimate at 200 Hz: 2 cm, 5 cm/s, 0.5 deg, 0.01 rad/s
    "sensors": {
        "noise_x": 0.02,
        "noise_z": 0.02,
        "noise_vx": 0.05,
        "noise_vz": 0.05,
        "noise_theta": math.radians(0.5),
        "noise_q": 0.01,
    },
    # 30 ms first-order lag; no reverse thrust; each pair at most m g: a thrust-to-weight ratio of two, the
    # paper's remark on Fig. 15 for this class of vehicle
    "motors": {"tau": 0.03, "T_min": 0.0, "T_max": _WEIGHT},
}

_KEYS = (WIND, SENSORS, MOTORS)


@dataclass(frozen=True)
class Disturbances:
    """Which optional components the loop has; all off by default.

    Attributes:
        wind: ``None`` (no Wind component) or one of :data:`WIND_MODES`.
        sensors: a Sensors component between the plant and everything that reads its state.
        motors: a Motors component between the allocator and the plant's thrust inputs.
    """

    wind: str | None = None
    sensors: bool = False
    motors: bool = False

    def __post_init__(self) -> None:
        if self.wind is not None and self.wind not in WIND_MODES:
            raise SystemDescriptionError(f"wind = {self.wind!r} is not one of {', '.join(WIND_MODES)}")

    @property
    def components(self) -> tuple[str, ...]:
        """The names of the components that are on, in the order wind, sensors, motors."""
        on = (self.wind is not None, self.sensors, self.motors)
        return tuple(name for name, flag in zip(_KEYS, on, strict=True) if flag)

    def _presets(self) -> list[tuple[str, dict[str, Value]]]:
        keys = {WIND: f"wind {self.wind}", SENSORS: SENSORS, MOTORS: MOTORS}
        return [(c, PRESETS[keys[c]]) for c in self.components]

    def parameters(self) -> dict[str, Value]:
        """The preset values of the components that are on, as ``component.variable``."""
        return {f"{c}.{k}": v for c, values in self._presets() for k, v in values.items()}

    def label(self) -> str:
        """``"wind dryden, sensors, motors"`` (empty when all are off)."""
        return ", ".join(f"wind {self.wind}" if c == WIND else c for c in self.components)

    def to_json(self) -> dict[str, str | bool]:
        """The ``"disturbances"`` object of a system file (only what is on)."""
        out: dict[str, str | bool] = {}
        if self.wind is not None:
            out[WIND] = self.wind
        out.update({c: True for c in (SENSORS, MOTORS) if c in self.components})
        return out

    @classmethod
    def from_json(cls, data: object, where: str) -> Disturbances:
        """From a system file's ``"disturbances"``: ``{"wind": "dryden", "sensors": true, "motors": true}``."""
        if not isinstance(data, dict):
            raise SystemDescriptionError(f'{where}: "disturbances" must be an object such as {{"wind": "dryden"}}')
        unknown = [str(k) for k in data if k not in _KEYS]
        if unknown:
            raise SystemDescriptionError(
                f'{where}: "disturbances" has no {", ".join(repr(k) for k in unknown)} (known: {", ".join(_KEYS)})'
            )
        wind = data.get(WIND)
        if wind is not None and wind not in WIND_MODES:
            raise SystemDescriptionError(
                f'{where}: "disturbances": wind = {wind!r} is not one of {", ".join(WIND_MODES)} (or null)'
            )
        for key in (SENSORS, MOTORS):
            if not isinstance(data.get(key, False), bool):
                raise SystemDescriptionError(f'{where}: "disturbances": {key} must be true or false')
        return cls(wind, bool(data.get(SENSORS, False)), bool(data.get(MOTORS, False)))
