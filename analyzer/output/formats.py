"""Text formats shared by the commands: CSV of float tables, JSON-safe values, the
resonance list as streamed JSON."""
from __future__ import annotations

import json
from typing import Callable, Iterator


def fmt_float(x: float) -> str:
    return repr(float(x))


def csv_text(header: list[str], table) -> str:
    """CSV of a float table [rows, columns]: each value in the shortest form that reads
    back to the same float (``repr``), a negative zero written as ``0.0``."""
    # a header field with a comma (the probe ``v(a,b)``) or a quote is quoted as RFC 4180 says
    lines = [",".join(f'"{h.replace(chr(34), chr(34) * 2)}"' if ("," in h or '"' in h) else h
                      for h in header)]
    # x + 0.0 is +0.0 for x = -0.0 (round to nearest) and x otherwise
    lines.extend(",".join(map(repr, [x + 0.0 for x in row])) for row in table.tolist())
    return "\n".join(lines) + "\n"


def voltage_json(v: complex):
    v = complex(v)
    return v.real if v.imag == 0 else {"re": v.real, "im": v.imag}


def json_safe(obj):
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [json_safe(v) for v in obj]
    return obj


def _json_number(x: float) -> str:
    return repr(x) if x - x == 0.0 else json.dumps(x)  # (json's NaN / Infinity)


def resonances_json(resonances, record: Callable | None = None, extra: dict | None = None) -> Iterator[str]:
    """``json.dumps(json_safe({"resonances": [...], **extra}), indent=1) + "\\n"`` of the
    modes, byte for byte, produced one mode at a time from the voltage arrays: 1,000,000
    nodes × 20 modes never become 20 million Python objects at once.

    Each mode is ``record(r)`` (default: frequency, Q when finite, excited) followed by
    its node voltages (a float, or ``{"re", "im"}``); ``extra`` adds top-level keys after
    the list."""
    def dump(obj, depth: int) -> str:  # json.dumps(indent=1) of obj nested ``depth`` deep
        return json.dumps(json_safe(obj), indent=1).replace("\n", "\n" + " " * depth)

    def tail() -> str:
        return "".join(f",\n {json.dumps(k)}: {dump(v, 1)}" for k, v in (extra or {}).items())

    if not resonances:
        yield '{\n "resonances": []' + tail() + "\n}\n"
        return
    yield '{\n "resonances": ['
    keys: list[str] | None = None
    for i, r in enumerate(resonances):
        head = record(r) if record is not None else {
            "frequency_hz": r.frequency_hz,
            **({"q": r.q} if r.q is not None and r.q != float("inf") else {}),
            "excited": r.excited}
        fields = "".join(f"\n   {json.dumps(k)}: {dump(v, 3)}," for k, v in head.items())
        names = list(r.voltages)
        if keys is None or len(keys) != len(names):
            keys = [json.dumps(n) for n in names]
        v = r.voltage_array()
        if not names:
            body = ' {}'
        elif v.dtype.kind == "c":
            body = " {" + ",".join(
                f"\n    {k}: {_json_number(x.real)}" if x.imag == 0 else
                f"\n    {k}: {{\n     \"re\": {_json_number(x.real)},\n     \"im\": {_json_number(x.imag)}\n    }}"
                for k, x in zip(keys, v.tolist())) + "\n   }"
        else:
            body = " {" + ",".join(f"\n    {k}: {_json_number(x)}" for k, x in zip(keys, v.tolist())) + "\n   }"
        yield ("," if i else "") + "\n  {" + fields + '\n   "voltages":' + body + "\n  }"
    yield "\n ]" + tail() + "\n}\n"
