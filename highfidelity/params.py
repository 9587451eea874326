"""Parameter machinery: frozen dataclasses with unit-suffixed fields, validated ranges,
TOML load/save and "did you mean" hints for mistyped keys.

Every parameter set of the toolkit (vehicles, turnout, life-model settings) is a frozen
dataclass deriving from :class:`Params`.  A field declares its allowed range with
:func:`param`; construction validates every field, so an invalid set cannot exist.

Errors are :class:`ParameterError` (a ``ValueError``) with a one-line message that names
the field and the allowed range; the command line turns them into exit code 2.
"""
from __future__ import annotations

import contextlib
import dataclasses
import difflib
import math
import os
import tomllib
from pathlib import Path
from typing import Any, ClassVar, Mapping, TypeVar

import tomli_w

__all__ = ["ParameterError", "Params", "param", "check_number", "did_you_mean",
           "atomic_open", "atomic_write_text", "output_directory", "output_file", "read_toml"]

P = TypeVar("P", bound="Params")


class ParameterError(ValueError):
    """Invalid user input: a one-line message naming the field and its allowed range."""


def did_you_mean(name: str, choices) -> str:
    """Return ' (did you mean 'x'?)' for the closest of ``choices``, or ''."""
    choices = list(choices)
    by_lower = {str(c).lower(): c for c in choices}  # 'Frieght' → 'freight' as 'frieght' does
    best = difflib.get_close_matches(str(name).lower(), list(by_lower), n=3, cutoff=0.5)
    best = [by_lower[b] for b in best]
    if not best:
        return ""
    return " (did you mean " + " or ".join(repr(b) for b in best) + "?)"


def _range_text(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


def check_number(
    name: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    integer: bool = False,
) -> float | int:
    """Validate one number and return it (as float, or int with ``integer=True``).

    Raises
    ------
    ParameterError
        If ``value`` is not a finite number inside the range, with a one-line message.
    """
    rng = _range_text(lo, hi, lo_open, hi_open)
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or value is None:
        raise ParameterError(f"{name}: expected {kind} in {rng}, got {_short_repr(value)}")
    try:
        if integer:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            v: float | int = int(value)
            if isinstance(value, str) and str(v) != value.strip():
                raise ValueError
        else:
            v = float(value)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float
        raise ParameterError(f"{name}: expected {kind} in {rng}, got {_short_repr(value)}") from None
    if not (isinstance(v, int) or math.isfinite(v)):  # a Python int is always finite
        raise ParameterError(f"{name}: expected a finite number in {rng}, got {_short_repr(value)}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ParameterError(f"{name}: {_num_text(v)} is out of range {rng}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ParameterError(f"{name}: {_num_text(v)} is out of range {rng}")
    return v


def _num_text(v: float | int) -> str:
    """``f"{v:g}"``, also for an integer too large for a float."""
    try:
        return f"{v:g}"
    except OverflowError:
        return f"{'-' if v < 0 else ''}~1e{int(abs(v).bit_length() * math.log10(2))}"


def _short_repr(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, so an error message stays one short line."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - e.g. an int beyond Python's digit limit
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def param(
    default: Any = dataclasses.MISSING,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    integer: bool = False,
    doc: str = "",
):
    """A dataclass field with an allowed range, checked when the set is constructed.

    Use ``lo=0, lo_open=True`` for strictly positive quantities.  Non-numeric fields
    (names, paths, tuples) are declared with plain ``dataclasses.field``.
    """
    meta = {
        "range": (lo, hi, lo_open, hi_open),
        "integer": integer,
        "doc": doc,
    }
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "wb", *, sync_dir: bool = False):
    """Open a hidden temporary next to ``path``; on success fsync and rename it over
    ``path``, on any error (or Ctrl-C) remove it — a crash never leaves a half-written
    file that later loads.  Every artifact writer of the toolkit goes through here.
    ``sync_dir`` also fsyncs the directory, so that the rename itself survives a power
    cut (``frog generate``'s parts, where a resumed run trusts what it finds)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if sync_dir:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _first_existing(path: Path) -> Path:
    """``path`` or the nearest of its parents that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def output_directory(path: str | Path, what: str = "--out", *, make: bool = True) -> Path:
    """``path`` as a directory to write into, made with its parents (``make=False``: only
    checked, before the work that fills it); a path that is a file, lies below one, or
    cannot be made → one-line ParameterError naming ``what`` (the option) — never an
    OSError traceback."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{what} {path}: exists and is not a directory")
    up = _first_existing(path)
    if not up.is_dir():
        raise ParameterError(f"{what} {path}: {up} is not a directory")
    if make:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"{what} {path}: cannot make the directory "
                                 f"({exc.strerror or exc})") from None
    return path


def output_file(path: str | Path, what: str = "--out", *, suffix: str | None = None,
                parents: bool = False) -> Path:
    """``path`` as a file to (over)write: not a directory, its directory existing (with
    ``parents``: or to be made by the writer, below directories that are), and ending in
    ``suffix`` (e.g. ``.parquet``) where one is given → else one-line ParameterError
    naming ``what``."""
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise ParameterError(f"{what} {path}: expected a {suffix} file name")
    if path.is_dir():
        raise ParameterError(f"{what} {path}: is a directory (expected a file name)")
    up = _first_existing(path.parent) if parents else path.parent
    if not up.is_dir():
        why = f"{up} is not a directory" if up.exists() else f"directory {up} does not exist"
        raise ParameterError(f"{what} {path}: {why}")
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, "w") as f:
        f.write(text)
    return Path(path)


def read_toml(path: str | Path) -> dict:
    """A TOML file as a dict; missing, unreadable or invalid files → one-line ParameterError."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:  # a directory, no permission, binary
        raise ParameterError(f"{path}: cannot be read as a TOML text file ({type(exc).__name__})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of every parameter set.  Subclasses are ``@dataclass(frozen=True)``."""

    #: Name used in error messages (``"vehicle"``, ``"turnout"`` ...).
    section_name: ClassVar[str] = "params"

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if "range" not in f.metadata:
                continue
            lo, hi, lo_open, hi_open = f.metadata["range"]
            v = check_number(
                f"{self.section_name}.{f.name}",
                getattr(self, f.name),
                lo,
                hi,
                lo_open=lo_open,
                hi_open=hi_open,
                integer=f.metadata["integer"],
            )
            object.__setattr__(self, f.name, v)
        self._check()

    def _check(self) -> None:
        """Cross-field checks of a subclass (raise ParameterError)."""

    # --- conversion -----------------------------------------------------------------
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Path):
                v = str(v)
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls: type[P], data: Mapping[str, Any], *, base: P | None = None) -> P:
        """Build from a mapping; keys not given keep ``base``'s (or the defaults').

        Unknown keys are rejected with a "did you mean" hint.
        """
        if not isinstance(data, Mapping):
            raise ParameterError(f"{cls.section_name}: expected a table of keys, got {type(data).__name__}")
        names = cls.field_names()
        for key in data:
            if key not in names:
                raise ParameterError(
                    f"{cls.section_name}: unknown key {key!r}{did_you_mean(key, names)}"
                )
        kwargs = dict(base.to_dict()) if base is not None else {}
        kwargs.update(data)
        types = {f.name: f.type for f in dataclasses.fields(cls)}
        for k, v in list(kwargs.items()):
            if isinstance(v, list) and "tuple" in str(types.get(k, "")):
                kwargs[k] = tuple(v)
        missing = [f.name for f in dataclasses.fields(cls) if f.name not in kwargs
                   and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            # a value given out of range is the more useful line; then the keys not given
            for f in dataclasses.fields(cls):
                if f.name in kwargs and "range" in f.metadata:
                    lo, hi, lo_open, hi_open = f.metadata["range"]
                    check_number(f"{cls.section_name}.{f.name}", kwargs[f.name], lo, hi,
                                 lo_open=lo_open, hi_open=hi_open, integer=f.metadata["integer"])
            more = f" and {len(missing) - 4} more" if len(missing) > 4 else ""
            raise ParameterError(f"{cls.section_name}: missing key(s) {', '.join(missing[:4])}{more}")
        try:
            return cls(**kwargs)
        except TypeError as exc:  # a required field missing
            raise ParameterError(f"{cls.section_name}: {exc}") from None

    def replace(self: P, **changes: Any) -> P:
        """A copy with some fields changed (validated; unknown names rejected)."""
        return type(self).from_dict(changes, base=self)

    # --- TOML -------------------------------------------------------------------------
    def to_toml(self, path: str | Path) -> Path:
        return atomic_write_text(path, tomli_w.dumps({self.section_name: self.to_dict()}))

    @classmethod
    def from_toml(cls: type[P], path: str | Path, *, base: P | None = None) -> P:
        data = read_toml(path)
        if set(data) == {cls.section_name}:
            data = data[cls.section_name]
        return cls.from_dict(data, base=base)
