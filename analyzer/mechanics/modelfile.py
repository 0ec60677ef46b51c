"""Model files in TOML (stdlib :mod:`tomllib`).

Schema (units as in :mod:`analyzer.mechanics.model`)::

    title = "..."                  # optional (default: the file name); description optional
    [beam]
    # (a) uniform beam, lumped as the report did
    sections = 20                  # at most MAX_SECTIONS = 100000
    length = 525.0                 # ft
    EI = 1.5e10                    # ton-ft²
    mu = 3.49                      # ton-sec²/ft²
    KAG = 3.0e6                    # optional, ton: adds shear flexibility Δx/KAG
    rotary_inertia_per_length = 0  # optional, ton-sec² (μ·r²): J_k = value·Δx
    # (b) station table
    masses = [...]                 # N+1 values, ton-sec²/ft
    bending_flexibility = [...]    # N-1 values (stations 1..N-1), (ton-ft)^-1
    shear_flexibility = [...]      # optional, N values (segments), ft/ton
    rotary_inertia = [...]         # optional, N values (segments), ton-ft-sec²
    length = 525.0                 # or dx = 26.25 (give one; sections optional, checked)
    # (c) station table from a CSV file
    data = "gopher_mariner_nonuniform"   # a data set shipped with the package, or
    table = "stations.csv"               # a CSV beside this file (relative path)
    shear = true                          # optional: false drops the shear column
    # length / dx optional (default: the file's "dx = ..." comment), rotary_inertia allowed
    [[sprung_mass]]                # any number
    station = 10
    mass = 45.81                   # or: fraction = 0.5 (of the station's mass)
    f0_cpm = 370                   # or: f0_hz, omega0 (rad/s), K (ton/ft)
    damping = 300.0                # optional damper in parallel with the spring, ton-sec/ft
                                   # (> 0; omit it for none)
    name = "engine"                # optional
    [scaling]                      # optional: default lambda = 2e-9, nu = 100, tau = dx
    lambda = 2e-9
    nu = 100
    tau = 26.25                    # optional, default dx
    alpha = 3.4e7                  # optional: used as given; a ScalingWarning when it is not
    beta = 5e4                     # tau²/(lambda·nu²) (alpha) or 1/(lambda·nu²) (beta)
    [damping]                      # optional
    loss_factor = 0.02             # hysteretic hull damping η >= 0: every beam stiffness k
                                   # (bending, shear; not the springs) becomes k·(1 + iη)
    [[force]]                      # any number: harmonic forces for `analyzer forced`
    station = 0
    amplitude = 10.0               # tons, for law = "constant" (the default law)
    phase_deg = 0.0                # optional
    law = "unbalance"              # or: a rotating unbalance, force m·r·ω²,
    unbalance = 0.001              #     m·r in ton-sec² (then no amplitude)
    [forced]                       # optional
    rpm = [165, 237, 285]          # speeds (cpm of the force) the report's forced section uses

Station-table CSV columns (``table`` / ``data``): ``station``, ``segment``, ``masses``,
``bending_flexibility``, ``shear_flexibility``, ``rotary_inertia`` (the keys above;
``mass``, ``bending_flex``, ``shear_flex`` are accepted aliases) and the printed settings
``mass_electrical_uF``, ``bending_flex_electrical_H``, ``shear_flex_electrical_H``. An
unknown key or column is an error naming it, the accepted names and the closest one.

Every problem raises :class:`ModelError` with ``Location(file, None)`` (or the line
of a TOML syntax error, or of the key at fault in ``[damping]``, ``[[force]]`` and
``[forced]``) and a message that starts with the key at fault.
"""
from __future__ import annotations

import math
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any

from ..errors import Location, ModelError
from ..inputs import InputError, InputReader, brief, quote
from .model import (
    FORCE_LAWS, Beam, Force, Model, Scaling, ScalingWarning, SprungMass, beam_from_station_table,
    read_station_table,
)
from .stations import did_you_mean

TOP_KEYS = {"title", "description", "beam", "sprung_mass", "scaling", "damping", "force", "forced"}
UNIFORM_KEYS = {"sections", "length", "EI", "mu", "KAG", "rotary_inertia_per_length"}
TABLE_KEYS = {"sections", "length", "dx", "masses", "bending_flexibility", "shear_flexibility",
              "rotary_inertia"}
CSV_KEYS = {"data", "table", "shear", "length", "dx", "sections", "rotary_inertia"}
BEAM_KEYS = UNIFORM_KEYS | TABLE_KEYS | CSV_KEYS
SPRUNG_KEYS = {"station", "mass", "fraction", "K", "omega0", "f0_cpm", "f0_hz", "damping", "name"}
SCALING_KEYS = {"lambda", "nu", "tau", "alpha", "beta"}
DAMPING_KEYS = {"loss_factor"}
FORCE_KEYS = {"station", "amplitude", "phase_deg", "law", "unbalance"}
FORCED_KEYS = {"rpm"}
#: most sections a model file may have. The lumped solver is banded (memory and time ~N
#: for the modes below a frequency: 100,000 sections with shear, rotary inertia and a
#: sprung mass take a few seconds and ~400 MB for the modes below 1,000 cpm,
#: docs/benchmarks.md W8); the cap keeps a typo such as sections = 100000000 an error,
#: not an out-of-memory kill
MAX_SECTIONS = 100_000


class _Ctx:
    def __init__(self, path: str | None, text: str | None = None, inputs: InputReader | None = None):
        self.location = Location(path, None)
        self.text = text
        self.inputs = inputs  # reads a table = CSV (None: a new InputReader)

    def error(self, message: str) -> ModelError:
        return ModelError(message, self.location)

    def error_at(self, message: str, line: int | None) -> ModelError:
        """An error at ``line`` of the file (the file alone when the line is unknown)."""
        return ModelError(message, Location(self.location.file, line) if line else self.location)


def _key(key: str) -> str:
    """A TOML key for a message: as it is when plain, else quoted (at most 80 characters)."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]{1,80}", key) else quote(key)


def _unknown(ctx: _Ctx, table: dict, allowed: set[str], prefix: str, where: str) -> None:
    """An unknown key is an error naming it, the accepted keys and the closest one."""
    for key in table:
        if key not in allowed:
            raise ctx.error(f"{prefix}{_key(key)}: unknown key{did_you_mean(key, allowed)}; the keys of "
                            f"{where} are {', '.join(sorted(allowed))}")


def _number(ctx: _Ctx, table: dict, key: str, prefix: str) -> float | None:
    if key not in table:
        return None
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ctx.error(f"{prefix}{key}: must be a number, got {brief(v)}")
    return float(v)


def _integer(ctx: _Ctx, table: dict, key: str, prefix: str) -> int | None:
    if key not in table:
        return None
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise ctx.error(f"{prefix}{key}: must be an integer, got {brief(v)}")
    return v


def _numbers(ctx: _Ctx, table: dict, key: str, prefix: str) -> list[float] | None:
    if key not in table:
        return None
    v = table[key]
    if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ctx.error(f"{prefix}{key}: must be a list of numbers")
    return [float(x) for x in v]


def _rewrap(ctx: _Ctx, exc: ModelError, prefix: str) -> ModelError:
    return ctx.error(f"{prefix}{exc.message}")


def _beam(ctx: _Ctx, t: Any, base: Path | None) -> Beam:
    p = "beam."
    if not isinstance(t, dict):
        raise ctx.error("beam: must be a table ([beam])")
    _unknown(ctx, t, BEAM_KEYS, p, "[beam]")
    kinds = []
    if {"EI", "mu"} & t.keys():
        kinds.append("uniform (EI, mu)")
    if {"masses", "bending_flexibility", "shear_flexibility"} & t.keys():
        kinds.append("station table (masses, bending_flexibility, ...)")
    if {"data", "table"} & t.keys():
        kinds.append("CSV (data/table)")
    if len(kinds) > 1:
        raise ctx.error(f"beam: two ways of giving the beam: {' and '.join(kinds)}; use one")
    if not kinds:
        raise ctx.error("beam: give EI and mu (uniform), masses and bending_flexibility (table), "
                        "or data/table (CSV)")
    sections = _integer(ctx, t, "sections", p)
    if sections is not None and sections > MAX_SECTIONS:
        raise ctx.error(f"beam.sections: {sections} is more than {MAX_SECTIONS} (the most a model "
                        "file may have; memory and time grow like N)")
    length = _number(ctx, t, "length", p)
    dx = _number(ctx, t, "dx", p)
    try:
        if kinds[0].startswith("uniform"):
            for key in ("dx", "rotary_inertia"):
                if key in t:
                    raise ctx.error(f"beam.{key}: not a key of a uniform beam (EI, mu)"
                                    + ("; use rotary_inertia_per_length" if key == "rotary_inertia" else
                                       "; give sections and length"))
            for key in ("sections", "length", "EI", "mu"):
                if key not in t:
                    raise ctx.error(f"beam.{key}: missing (a uniform beam needs sections, length, EI, mu)")
            return Beam.uniform(length, _number(ctx, t, "EI", p), _number(ctx, t, "mu", p), sections,
                                KAG=_number(ctx, t, "KAG", p),
                                rotary_inertia_per_length=_number(ctx, t, "rotary_inertia_per_length", p))
        for key in ("KAG", "rotary_inertia_per_length"):
            if key in t:
                raise ctx.error(f"beam.{key}: only for a uniform beam (EI, mu); "
                                "a station table gives shear_flexibility / rotary_inertia per segment")
        rotary = _numbers(ctx, t, "rotary_inertia", p)
        if kinds[0].startswith("station"):
            for key in ("masses", "bending_flexibility"):
                if key not in t:
                    raise ctx.error(f"beam.{key}: missing (a station table needs masses and bending_flexibility)")
            if "shear" in t:
                raise ctx.error("beam.shear: only with data/table (CSV); omit shear_flexibility instead")
            if length is None and dx is None:
                raise ctx.error("beam.length: missing (give length or dx)")
            masses = _numbers(ctx, t, "masses", p)
            beam = Beam.from_table(masses, _numbers(ctx, t, "bending_flexibility", p),
                                   _numbers(ctx, t, "shear_flexibility", p), rotary, dx=dx, length=length)
        else:
            if "data" in t and "table" in t:
                raise ctx.error("beam.data: give data (a shipped data set) or table (a CSV file), not both")
            if "data" in t:
                src = t["data"]
                if not isinstance(src, str):
                    raise ctx.error(f"beam.data: must be a string, got {brief(src)}")
                if "/" in src or "\\" in src or src.lower().endswith(".csv"):
                    raise ctx.error(f"beam.data: {quote(src)} is a file; use table = {quote(src)}")
            else:
                src = t["table"]
                if not isinstance(src, str):
                    raise ctx.error(f"beam.table: must be a string (a CSV path), got {brief(src)}")
                path = Path(src)
                if not path.is_absolute() and base is not None:
                    path = base / path
                src = str(path)  # (read through ctx.inputs: missing, a FIFO, outside the policy ...)
            shear = t.get("shear", True)
            if not isinstance(shear, bool):
                raise ctx.error(f"beam.shear: must be true or false, got {brief(shear)}")
            table = read_station_table(src, inputs=ctx.inputs) if "table" in t else read_station_table(src)
            if length is None and dx is None and table.dx is None:
                raise ctx.error("beam.length: missing (the CSV gives no 'dx = ...'; give length or dx)")
            if rotary is not None and table.rotary_inertia is not None:
                raise ctx.error(f"beam.rotary_inertia: {src} has a rotary_inertia column too; give it in one place")
            beam = beam_from_station_table(table, shear=shear, dx=dx, length=length)
            if rotary is not None:
                beam = Beam.from_table(beam.masses, beam.bending_flexibility, beam.shear_flexibility,
                                       rotary, dx=beam.dx, source=beam.source)
    except ModelError as exc:
        if exc.location is ctx.location:
            raise
        raise _rewrap(ctx, exc, p) from None
    if beam.sections > MAX_SECTIONS:
        key = "masses" if "masses" in t else "table" if "table" in t else "data"
        raise ctx.error(f"beam.{key}: {beam.sections} sections are more than {MAX_SECTIONS} (the most a "
                        "model file may have; memory and time grow like N)")
    if sections is not None and sections != beam.sections:
        raise ctx.error(f"beam.sections: {sections} disagrees with the table's {beam.sections} sections "
                        f"({beam.sections + 1} masses)")
    return beam


def _sprung(ctx: _Ctx, items: Any, beam: Beam) -> tuple[SprungMass, ...]:
    if isinstance(items, dict):
        items = [items]
    if not isinstance(items, list):
        raise ctx.error("sprung_mass: must be an array of tables ([[sprung_mass]])")
    out = []
    for i, t in enumerate(items):
        p = f"sprung_mass[{i}]."
        if not isinstance(t, dict):
            raise ctx.error(f"sprung_mass[{i}]: must be a table")
        _unknown(ctx, t, SPRUNG_KEYS, p, "[[sprung_mass]]")
        station = _integer(ctx, t, "station", p)
        if station is None:
            raise ctx.error(f"{p}station: missing")
        if not 0 <= station <= beam.sections:
            raise ctx.error(f"{p}station: {station} is out of range 0..{beam.sections}")
        if "mass" in t and "fraction" in t:
            raise ctx.error(f"{p}mass: two ways of giving the mass (mass and fraction); use one")
        if "mass" not in t and "fraction" not in t:
            raise ctx.error(f"{p}mass: missing (give mass or fraction)")
        stiff = [k for k in ("K", "omega0", "f0_cpm", "f0_hz") if k in t]
        if len(stiff) > 1:
            raise ctx.error(f"{p}{stiff[1]}: two ways of giving the spring ({', '.join(stiff)}); use one")
        if not stiff:
            raise ctx.error(f"{p}K: missing (give K, omega0, f0_cpm or f0_hz)")
        name = t.get("name")
        if name is not None and not isinstance(name, str):
            raise ctx.error(f"{p}name: must be a string, got {brief(name)}")
        try:
            out.append(SprungMass.from_spec(
                station, beam=beam, mass=_number(ctx, t, "mass", p), fraction=_number(ctx, t, "fraction", p),
                K=_number(ctx, t, "K", p), omega0=_number(ctx, t, "omega0", p),
                f0_cpm=_number(ctx, t, "f0_cpm", p), f0_hz=_number(ctx, t, "f0_hz", p),
                damping=_number(ctx, t, "damping", p), name=name,
            ))
        except ModelError as exc:
            if exc.location is ctx.location:
                raise
            raise _rewrap(ctx, exc, p) from None
    return tuple(out)


def _scaling(ctx: _Ctx, t: Any, beam: Beam) -> Scaling:
    p = "scaling."
    if not isinstance(t, dict):
        raise ctx.error("scaling: must be a table ([scaling])")
    _unknown(ctx, t, SCALING_KEYS, p, "[scaling]")
    for key in ("lambda", "nu"):
        if key not in t:
            raise ctx.error(f"scaling.{key}: missing")
    vals = {k: _number(ctx, t, k, p) for k in SCALING_KEYS}
    tau = vals["tau"] if vals["tau"] is not None else beam.dx
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ScalingWarning)
            scaling = Scaling(vals["lambda"], vals["nu"], tau, alpha=vals["alpha"], beta=vals["beta"])
    except ModelError as exc:
        raise _rewrap(ctx, exc, p) from None
    for w in caught:  # re-issued at the model file's line of the key, not at this module's
        if not issubclass(w.category, ScalingWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            continue
        key = str(w.message).split(":", 1)[0]
        warnings.warn_explicit(f"{p}{w.message}", ScalingWarning, ctx.location.file or "<model>",
                               _key_line(ctx.text, key), registry=_WARNED)
    return scaling


def _table_line(text: str | None, table: str, index: int | None = None, key: str | None = None) -> int | None:
    """1-based line of ``key = ...`` in ``[table]`` (``index`` None) or in the ``index``-th
    ``[[table]]``; the table's header line when the key is not there; ``None`` when the
    table has no header line (an inline table) or the text is unknown."""
    if not text:
        return None
    header = re.compile(r"\s*(\[\[?)\s*([A-Za-z0-9_.-]+)\s*\]\]?\s*(#.*)?$")
    inside, count, found = False, -1, None
    for i, line in enumerate(text.splitlines(), 1):
        m = header.match(line)
        if m:
            aot = m.group(1) == "[["
            inside = m.group(2) == table and aot == (index is not None)
            if inside and aot:
                count += 1
                inside = count == index
            if inside:
                found = i
            continue
        if inside and key and re.match(rf"\s*{re.escape(key)}\s*=", line):
            return i
    return found


def _strict_table(ctx: _Ctx, t: Any, name: str, keys: set[str]) -> None:
    """``[name]`` must be a table of ``keys`` only: an error at the table's (or the key's) line."""
    if not isinstance(t, dict):
        raise ctx.error_at(f"{name}: must be a table ([{name}])", _table_line(ctx.text, name))
    for key in t:
        if key not in keys:
            raise ctx.error_at(f"{name}.{_key(key)}: unknown key{did_you_mean(key, keys)}; the keys of [{name}] "
                               f"are {', '.join(sorted(keys))}", _table_line(ctx.text, name, key=key))


def _damping(ctx: _Ctx, t: Any) -> float:
    p = "damping."
    _strict_table(ctx, t, "damping", DAMPING_KEYS)
    line = _table_line(ctx.text, "damping", key="loss_factor")
    if "loss_factor" not in t:
        raise ctx.error_at(f"{p}loss_factor: missing (the hysteretic loss factor of the hull, e.g. 0.02)", line)
    v = t["loss_factor"]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ctx.error_at(f"{p}loss_factor: must be a number, got {v!r}", line)
    if not math.isfinite(v) or v < 0:
        raise ctx.error_at(f"{p}loss_factor: must be a non-negative number (0: no hull damping), got {v!r}",
                           line)
    return float(v)


def _forces(ctx: _Ctx, items: Any, beam: Beam) -> tuple[Force, ...]:
    if isinstance(items, dict):
        items = [items]
    if not isinstance(items, list):
        raise ctx.error_at("force: must be an array of tables ([[force]])", _table_line(ctx.text, "force", 0))
    out = []
    for i, t in enumerate(items):
        p = f"force[{i}]."

        def line(key: str | None = None, _i: int = i) -> int | None:
            return _table_line(ctx.text, "force", _i, key)

        if not isinstance(t, dict):
            raise ctx.error_at(f"force[{i}]: must be a table", line())
        for key in t:
            if key not in FORCE_KEYS:
                raise ctx.error_at(f"{p}{key}: unknown key{did_you_mean(key, FORCE_KEYS)}; the keys of [[force]] "
                                   f"are {', '.join(sorted(FORCE_KEYS))}", line(key))
        station = t.get("station")
        if station is None:
            raise ctx.error_at(f"{p}station: missing (the station the force acts at, 0..{beam.sections})", line())
        if isinstance(station, bool) or not isinstance(station, int):
            raise ctx.error_at(f"{p}station: must be an integer, got {station!r}", line("station"))
        if not 0 <= station <= beam.sections:
            raise ctx.error_at(f"{p}station: {station} does not exist: the beam has stations 0..{beam.sections}",
                               line("station"))
        law = t.get("law", "constant")
        if not isinstance(law, str):
            raise ctx.error_at(f"{p}law: must be a string ({' or '.join(FORCE_LAWS)}), got {law!r}", line("law"))
        values = {}
        for key in ("amplitude", "phase_deg", "unbalance"):
            v = t.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ctx.error_at(f"{p}{key}: must be a number, got {v!r}", line(key))
            values[key] = None if v is None else float(v)
        try:
            out.append(Force(station, amplitude=values["amplitude"], law=law, unbalance=values["unbalance"],
                             phase_deg=0.0 if values["phase_deg"] is None else values["phase_deg"]))
        except ModelError as exc:
            key = exc.message.split(":", 1)[0]
            raise ctx.error_at(f"{p}{exc.message}", line(key if key in FORCE_KEYS else None)) from None
    return tuple(out)


def _forced(ctx: _Ctx, t: Any) -> tuple[float, ...]:
    p = "forced."
    _strict_table(ctx, t, "forced", FORCED_KEYS)
    line = _table_line(ctx.text, "forced", key="rpm")
    rpm = t.get("rpm")
    if rpm is None:
        raise ctx.error_at(f"{p}rpm: missing (the speeds, rpm, at which the report draws the forced response)",
                           line)
    if not isinstance(rpm, list) or not rpm or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in rpm):
        raise ctx.error_at(f"{p}rpm: must be a non-empty list of numbers (rpm), got {rpm!r}", line)
    for x in rpm:
        if not math.isfinite(x) or x <= 0:
            raise ctx.error_at(f"{p}rpm: speeds must be positive (rpm), got {x!r}", line)
    return tuple(float(x) for x in rpm)


#: warnings already shown (a model loaded twice in one run warns once)
_WARNED: dict = {}


def _key_line(text: str | None, key: str) -> int:
    """1-based line of the first ``key = ...`` in ``text`` (0 when unknown)."""
    if text:
        for i, line in enumerate(text.splitlines(), 1):
            if re.match(rf"\s*{re.escape(key)}\s*=", line):
                return i
    return 0


def _strip_location(message: str) -> tuple[str, int | None]:
    m = re.search(r"\(at line (\d+), column \d+\)", message)
    return message, (int(m.group(1)) if m else None)


def parse_model(data: dict, path: str | Path | None = None, text: str | None = None, *,
                inputs: InputReader | None = None) -> Model:
    """A :class:`Model` from an already parsed TOML document (a dict).

    ``text`` (the TOML source, optional) lets warnings point at the line of their key;
    ``inputs`` reads a ``table =`` CSV (:class:`~analyzer.inputs.InputReader`).
    """
    ctx = _Ctx(None if path is None else str(path), text, inputs)
    base = None if path is None else Path(path).parent
    if not isinstance(data, dict):
        raise ctx.error("model: must be a TOML table")
    _unknown(ctx, data, TOP_KEYS, "", "the top level")
    title = data.get("title", Path(path).stem if path is not None else "")
    if not isinstance(title, str):
        raise ctx.error(f"title: must be a string, got {brief(title)}")
    if "description" in data and not isinstance(data["description"], str):
        raise ctx.error("description: must be a string")
    if "beam" not in data:
        raise ctx.error("beam: missing ([beam] table)")
    beam = _beam(ctx, data["beam"], base)
    sprung = _sprung(ctx, data.get("sprung_mass", []), beam)
    scaling = _scaling(ctx, data["scaling"], beam) if "scaling" in data else Scaling(2e-9, 100.0, beam.dx)
    eta = _damping(ctx, data["damping"]) if "damping" in data else 0.0
    forces = _forces(ctx, data["force"], beam) if "force" in data else ()
    rpm = _forced(ctx, data["forced"]) if "forced" in data else ()
    if rpm and not forces:  # nothing would use the list: refuse rather than ignore it
        raise ctx.error_at("forced.rpm: the model has no [[force]] entries; the rpm list is for the report's "
                           "forced-response section, which drives the model with them",
                           _table_line(ctx.text, "forced", key="rpm"))
    try:
        model = Model(title, beam, sprung, scaling, loss_factor=eta, forces=forces, forced_rpm=rpm)
    except ModelError as exc:  # pragma: no cover - everything is checked above
        raise ctx.error(exc.message) from None
    from .compile import check_analog_values

    try:  # element values that overflow or underflow (extreme inputs or scalings)
        check_analog_values(model)
    except ModelError as exc:
        raise ctx.error(exc.message) from None
    return model


def loads_model(text: str, path: str | Path | None = None, *, inputs: InputReader | None = None) -> Model:
    """A :class:`Model` from TOML text (``path`` names it in errors and anchors ``table``;
    ``inputs`` reads the table)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg, line = _strip_location(str(exc))
        raise ModelError(f"TOML syntax: {msg}", Location(None if path is None else str(path), line)) from None
    return parse_model(data, path, text, inputs=inputs)


def load_model(path: str | Path, *, inputs: InputReader | None = None) -> Model:
    """Read a beam / sprung-mass model file (TOML; the schema is in the README).

    Units are the report's: tons, feet, seconds (masses in ton-sec²/ft, EI in ton-ft²,
    frequencies in cpm unless a key says Hz or rad/s). Every key is checked; an unknown
    key or a bad value raises :class:`~analyzer.errors.ModelError` with ``FILE:LINE``.

    Example
    -------
    >>> from analyzer import load_model
    >>> model = load_model("models/gopher_uniform_sprung.toml")
    >>> model.beam.sections, model.sprung_masses[0].station
    (20, 10)
    """
    p = Path(path)
    # a regular UTF-8 file (a byte-order mark is fine) of bounded size; ``inputs`` also
    # reads the table and lists both files (the command protects them from its outputs)
    reader = inputs if inputs is not None else InputReader()
    try:
        text = reader.read(str(path), what="model file", confine=False).text
    except InputError as exc:
        raise ModelError(exc.message, exc.location) from None
    return loads_model(text, p, inputs=reader)
