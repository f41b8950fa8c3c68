"""PDS3 labels written through pvl's PDS label encoder: the one label layer every mission's product writer uses.

A writer builds the label's body as a `pvl.PVLModule` of keywords, `group(...)`s and `data_object(...)`s with
plain values (see `value`); this module encodes it (`PdsLabelEncoder`), adds the record bookkeeping
(RECORD_TYPE, RECORD_BYTES, FILE_RECORDS, LABEL_RECORDS and the ^pointer to the data) and writes label and
data as one attached-label file, atomically.

What pvl 1.3's `PDSLabelEncoder` does, and what this layer adds (checked by tests/sim/test_pds3_label.py):
- dates: it drops zero seconds (12:30Z) and writes milliseconds unpadded (5 ms as ".5", which reads back as
  500 ms); `PdsLabelEncoder` writes HH:MM:SS[.fff]Z always.
- numbers: it writes `str(float)` (1e-05, no decimal point: not an ODL real); here 10 significant digits,
  always with a decimal point and an upper-case exponent (1.0E-5), and NaN or infinity are refused. numpy
  scalars, arrays and tuples, which it refuses to serialise, are turned into Python numbers and lists.
- units: `pvl.collections.Quantity(value, "m")` is written `1.5 <m>` (ODL allows units on numbers only).
- strings: identifiers bare (ROVER_FRAME), other short printable strings as 'symbols', the rest as "text";
  it writes the reserved words (END, GROUP, OBJECT) and NULL, TRUE, FALSE bare, which breaks the label or
  reads back as another type: here those are quoted, and a boolean is written from a Python bool. A string
  with both quote characters, or a character outside printable ASCII, is refused naming its keyword.
- layout: it wraps statements past 80 characters and aligns '=' per block; here every statement is one line
  and '=' sits at column 32 (MIPL's MER labels at 35), so a statement is found by its text in a label.
- keywords of more than 30 characters are refused (ODL's limit), by pvl.
"""

from __future__ import annotations

import datetime
import math
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tracker.errors import ProductError
from tracker.support.atomic_file import atomic_write_bytes

with warnings.catch_warnings():  # pvl 1.3 warns about its own deprecated Units class when imported
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import pvl
    from pvl.collections import Quantity

#: the keywords this layer writes itself, in this order, at the head of every label
RECORD_KEYWORDS = ("PDS_VERSION_ID", "RECORD_TYPE", "RECORD_BYTES", "FILE_RECORDS", "LABEL_RECORDS")
#: the column (0-based) of every statement's '=' in a label (the tests and tools find a statement by its text)
EQUALS_COLUMN = 31
#: significant digits of a real number in a label: the flight camera models need about 7
REAL_DIGITS = 10


class Text(str):
    """A string written as "text" (double quotes) whatever it holds: a pointer's file name, as PDS3 writes
    it (`^IMAGE = ("FILE.IMG", 25)`), which the encoder would otherwise write as a 'symbol'."""


class PdsLabelEncoder(pvl.encoder.PDSLabelEncoder):
    """pvl's PDS3 label encoder with the project's fixes and layout (see the module docstring)."""

    def format(self, s: str, level: int = 0) -> str:
        return level * self.indent * " " + s  # one statement per line: no wrapping

    def encode_module(self, module: Mapping[str, Any], level: int = 0) -> str:
        lines = []
        for key, val in module.items():
            if isinstance(val, Mapping):
                lines.append(self.encode_aggregation_block(key, val, level))
            else:
                key_len = max(EQUALS_COLUMN - 1 - level * self.indent, len(key))
                lines.append(self.encode_assignment(key, val, level, key_len))
        return self.newline.join(lines)

    def encode_simple_value(self, value: Any) -> str:
        if isinstance(value, float):
            return format_real(value)
        return str(super().encode_simple_value(value))

    def encode_string(self, value: Any) -> str:
        s = str(value)
        if isinstance(value, Text):
            if '"' in s:
                raise ValueError(f"a text value cannot hold a double quote: {s[:40]!r}")
            return f'"{s}"'
        bare = str(super().encode_string(s))
        if bare == s and s and (s.upper() in self.grammar.reserved_keywords
                                or not isinstance(self.decoder.decode_simple_value(s), str)):
            return f"'{s}'"  # END, GROUP, NULL, TRUE ... as text, not as the keyword
        return bare

    def encode_time(self, value: datetime.time | datetime.datetime) -> str:
        offset = value.utcoffset()
        if offset is not None and offset != datetime.timedelta(0):
            raise ValueError(f"PDS3 labels hold UTC times only, not {value}")
        ms = f".{value.microsecond // 1000:03d}" if value.microsecond else ""
        return f"{value:%H:%M:%S}{ms}Z"


def format_real(x: float) -> str:
    """An ODL real: REAL_DIGITS significant digits, a decimal point always, an upper-case exponent."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"cannot write a non-finite number ({v}) into a PDS3 label")
    s = f"{v:.{REAL_DIGITS}g}"
    if "e" in s:
        mant, exp = s.split("e")
        return f"{mant if '.' in mant else mant + '.0'}E{int(exp)}"
    return s if "." in s else s + ".0"


def quantity(x: float, unit: str) -> Quantity:
    """A number with its unit, written `1.5 <m>`."""
    return Quantity(float(x), unit)


def vector(values: Iterable[float], unit: str | None = None) -> list[Any]:
    """A sequence of reals (each with `unit` when given), written `(1.0, 2.0)` or `(1.0 <m>, 2.0 <m>)`."""
    return [float(v) if unit is None else quantity(v, unit) for v in values]


def group(items: Iterable[tuple[str, Any]]) -> pvl.PVLGroup:
    """A GROUP (PDS3: keywords only, none repeated, nothing nested)."""
    return pvl.PVLGroup([(k, value(v, k)) for k, v in items])


def data_object(items: Iterable[tuple[str, Any]]) -> pvl.PVLObject:
    """An OBJECT describing data (IMAGE): the label's ^pointer names it."""
    return pvl.PVLObject([(k, value(v, k)) for k, v in items])


def value(v: Any, key: str = "value") -> Any:
    """`v` as a value pvl can encode: numpy scalars and arrays, and tuples, become Python numbers and lists;
    a string outside printable ASCII, or a non-finite number, raises `ProductError` naming `key`."""
    if isinstance(v, pvl.PVLGroup | pvl.PVLObject | Quantity | datetime.date | datetime.time):
        return v
    if isinstance(v, np.ndarray | tuple | list):
        return [value(x, key) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        if not math.isfinite(float(v)):
            raise ProductError(f"label keyword {key}: cannot write the non-finite number {float(v)}")
        return float(v)
    if isinstance(v, str):
        if not (v.isascii() and v.isprintable()):
            raise ProductError(f"label keyword {key}: {v[:40]!r} has a character outside printable ASCII")
        return v
    raise ProductError(f"label keyword {key}: cannot write a {type(v).__name__} ({v!r:.40})")


def label_module(items: Iterable[tuple[str, Any]]) -> pvl.PVLModule:
    """A label body: keywords (values as `value` takes them), `group`s and `data_object`s, in order."""
    return pvl.PVLModule([(k, v if isinstance(v, pvl.PVLGroup | pvl.PVLObject) else value(v, k))
                          for k, v in items])


def encode_label(module: pvl.PVLModule) -> str:
    """The ODL text of `module` (CRLF line ends, ending in END), or `ProductError` naming the keyword pvl
    refused."""
    encoder = PdsLabelEncoder()
    try:
        return str(pvl.dumps(module, encoder=encoder))
    except (ValueError, TypeError) as err:
        raise ProductError(f"cannot write the PDS3 label: {_refused_keyword(module, encoder)}{err}") from err


def _refused_keyword(module: Mapping[str, Any], encoder: PdsLabelEncoder, where: str = "") -> str:
    for key, val in module.items():
        if isinstance(val, Mapping):
            found = _refused_keyword(val, encoder, f"{where}{key}.")
            if found:
                return found
            continue
        try:
            encoder.encode_assignment(key, val)
        except (ValueError, TypeError):
            return f"keyword {where}{key}: "
    return ""


def attached_label(body: pvl.PVLModule, *, record_bytes: int, data_records: int, pointer: str = "IMAGE",
                   version: tuple[str, str] = ("PDS_VERSION_ID", "PDS3")) -> bytes:
    """The label of an attached-label file, padded with spaces to whole records of `record_bytes`: the record
    keywords, the pointer `^<pointer>` to the first data record, then `body`. The label states its own
    length (LABEL_RECORDS, FILE_RECORDS, the pointer), so its record count is iterated to a fixed point.
    version : the first statement, PDS_VERSION_ID = PDS3, or ODL_VERSION_ID = ODL3 for the ODL label MSL's
    images carry inside beside a detached PDS3 label."""
    if version not in (("PDS_VERSION_ID", "PDS3"), ("ODL_VERSION_ID", "ODL3")):
        raise ProductError(f"label version {version} is not allowed; allowed: PDS_VERSION_ID = PDS3, ODL_VERSION_ID = ODL3")
    clash = [k for k in (*RECORD_KEYWORDS, "ODL_VERSION_ID", f"^{pointer}") if k in body]
    if clash:
        raise ProductError(f"label body sets {', '.join(clash)}: the label layer writes those itself")
    label_records = 1
    for _ in range(10):
        head = [version, ("RECORD_TYPE", "FIXED_LENGTH"), ("RECORD_BYTES", record_bytes),
                ("FILE_RECORDS", label_records + data_records), ("LABEL_RECORDS", label_records),
                (f"^{pointer}", label_records + 1)]
        raw = encode_label(label_module([*head, *body.items()])).encode("ascii")
        need = -(-len(raw) // record_bytes)
        if need <= label_records:
            break
        label_records = need
    return raw + b" " * (label_records * record_bytes - len(raw))


def write_attached_product(path: str | Path, body: pvl.PVLModule, *, record_bytes: int, data: bytes,
                           what: str, pointer: str = "IMAGE",
                           version: tuple[str, str] = ("PDS_VERSION_ID", "PDS3")) -> Path:
    """Write a PDS3 file at `path`, atomically: `attached_label(body)` and then `data` (whole records of
    `record_bytes`). `what` names the product in errors. Returns the path written."""
    if record_bytes < 1 or len(data) % record_bytes:
        raise ProductError(f"{what}: {len(data)} data bytes are not whole records of {record_bytes} bytes")
    raw = attached_label(body, record_bytes=record_bytes, data_records=len(data) // record_bytes, pointer=pointer,
                         version=version)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write_bytes(out, raw + data)
    except OSError as err:
        raise ProductError(f"{out}: cannot write the {what}: {err}") from err
    return out
