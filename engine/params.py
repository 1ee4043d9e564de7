"""The one parameter language: ``kind:key=value,...`` for agents, games and learner settings.

Agent specs (``td:model=PATH,ply=2``), games named on the command line (``checkers:rules=openspiel``)
and learner settings (``--set lam=0.7``) are split here and typed here, from one declared source: the
signature of the factory that takes them (a parameter's annotation, else the type of its default).
Nothing else declares a parameter's type, so what a spec accepts cannot drift from what the code takes.

Grammar::

    spec  := kind [":" item ("," item)*] ["#" label]
    item  := key "=" value
    value := text up to the next top-level comma  |  "[" text "]"

A value may itself be a spec (``eval=td:model=PATH``). It runs to the next comma, so a nested spec with
one parameter needs no brackets (every spec written so far keeps working); a nested spec with more than
one parameter is bracketed: ``eval=[td:model=PATH,ply=1]``, ``human:hint=[td:model=PATH,ply=2]``.
Brackets nest, and one pair around a whole value is removed. A ``--set KEY=VALUE`` takes its VALUE
whole, commas included (``--set patterns=012345,456789``).

Types: ``bool`` (true/false, yes/no, on/off, 1/0), ``int`` (``1e6`` reads as 1000000), ``float``,
``str``, ``tuple[int, ...]`` (``64x32``, ``64,32`` or ``[64,32]``), ``Spec`` (a nested spec) and
``X | None``. Values already of the right type pass unchanged, so a factory may be called with typed
values or with a spec's strings alike.
"""
from __future__ import annotations

import functools
import inspect
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, TypeVar

from engine.game import TdplayError

SKIPPED = ("self", "game")          # what a factory is handed, never set by a spec
TRUE, FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")

# saved-config keys renamed since they were written: read under their current name when loading
OLD_NAMES: dict[str, str] = {"lambda": "lam"}


@dataclass(frozen=True)
class Spec:
    """A parsed ``kind:key=value,...``; ``params`` hold the value texts; ``str()`` is the text it came from."""

    kind: str
    params: dict[str, str] = field(default_factory=dict)
    text: str = ""

    def __str__(self) -> str:
        return self.text or self.kind

    @classmethod
    def parse(cls, text: str, what: str = "spec") -> "Spec":
        kind, params = parse_spec(text, what)
        return cls(kind, params, _unbracket(text.strip()))


def _unbracket(text: str) -> str:
    """``[a,b]`` -> ``a,b`` when the brackets enclose the whole text (one pair removed)."""
    if text.startswith("[") and text.endswith("]") and _depth_ok(text[1:-1]):
        return text[1:-1].strip()
    return text


def _depth_ok(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if depth < 0:
            return False
    return depth == 0


def split_items(text: str, what: str = "spec") -> list[str]:
    """Split at the commas outside brackets: ``a=1,eval=[td:model=x,ply=1]`` -> two items."""
    items, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
            if depth < 0:
                raise TdplayError(f"bad {what} {text!r}: ']' without '['")
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    if depth:
        raise TdplayError(f"bad {what} {text!r}: '[' without ']'")
    items.append(text[start:])
    return items


def parse_item(item: str, what: str = "spec", *, whole: str = "") -> tuple[str, str]:
    """``key=value`` -> (key, value) with one pair of brackets around the value removed."""
    key, eq, value = item.partition("=")
    if not eq or not key.strip():
        raise TdplayError(f"bad {what} {whole or item!r}: expected key=value, got {item!r}")
    return key.strip(), _unbracket(value.strip())


def parse_spec(spec: str, what: str = "agent spec") -> tuple[str, dict[str, str]]:
    """Split ``kind:key=value,...`` into the kind and a dict of the value texts (untyped)."""
    kind, _, rest = spec.strip().partition(":")
    kind = kind.strip()
    if not kind:
        raise TdplayError(f"empty {what} {spec!r}")
    params: dict[str, str] = {}
    if rest.strip():
        for item in split_items(rest, what):
            key, value = parse_item(item, what, whole=spec)
            params[key] = value
    return kind, params


def parse_setting(text: str, what: str = "setting") -> tuple[str, str]:
    """One ``KEY=VALUE`` of ``--set``: the VALUE is taken whole (commas included)."""
    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise TdplayError(f"{what} expects KEY=VALUE, got {text!r}")
    return key.strip(), value.strip()


# ---- types ----------------------------------------------------------------------------------------
def expected(tp: Any) -> str:
    """How a bad value's message names the type: ``ply='x' is not an integer``."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if _is_union(tp):
        return " or ".join(expected(a) for a in args)
    if tp is bool:
        return "true or false"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is Spec:
        return "a spec (kind:key=value,...)"
    if tp is tuple or typing.get_origin(tp) is tuple:
        return "integers such as 64x32"
    return "a string"


def _is_union(tp: Any) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def coerce(value: Any, tp: Any) -> Any:
    """``value`` (a spec's text, or already typed) as type ``tp``; ValueError if it is not one."""
    if value is None or tp is Any or tp is inspect.Parameter.empty:
        return value
    if _is_union(tp):
        members = [a for a in typing.get_args(tp) if a is not type(None)]
        for member in members:
            if _is_instance(value, member):
                return value
        for member in members:
            try:
                return coerce(value, member)
            except (ValueError, TypeError):
                pass
        raise ValueError(value)
    if tp is bool:
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower()
        if text in TRUE or text in FALSE:
            return text in TRUE
        raise ValueError(value)
    if tp is int:
        if isinstance(value, bool):
            raise ValueError(value)
        if isinstance(value, int):
            return value
        if isinstance(value, float):
            if value.is_integer():
                return int(value)
            raise ValueError(value)
        text = str(value).strip()
        try:
            return int(text)
        except ValueError:
            number = float(text)          # 1e6, 2.0
            if not number.is_integer():
                raise
            return int(number)
    if tp is float:
        if isinstance(value, bool):
            raise ValueError(value)
        return float(value)
    if tp is tuple or typing.get_origin(tp) is tuple:
        if isinstance(value, (tuple, list)):
            return tuple(int(x) for x in value)
        text = _unbracket(str(value).strip())
        return tuple(int(x) for x in text.replace("x", ",").split(",") if x.strip())
    if tp is Spec:
        return value if isinstance(value, Spec) else Spec.parse(str(value), "nested spec")
    if tp is str:
        return str(value)
    return value


def _is_instance(value: Any, tp: Any) -> bool:
    if tp is float:
        return isinstance(value, float)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(tp, type) and isinstance(value, tp)


# ---- one declared source per factory: its signature -----------------------------------------------
@functools.lru_cache(maxsize=None)
def _declared(factory: Callable[..., Any]) -> tuple[dict[str, Any], bool]:
    target = inspect.unwrap(factory)
    hints_of = target.__init__ if inspect.isclass(target) else target
    try:
        hints = typing.get_type_hints(hints_of)
    except Exception:                      # an annotation that does not resolve: fall back to defaults
        hints = {}
    declared: dict[str, Any] = {}
    takes_more = False
    for name, p in inspect.signature(target).parameters.items():
        if p.kind is p.VAR_KEYWORD:
            takes_more = True
            continue
        if name in SKIPPED or p.kind in (p.VAR_POSITIONAL, p.POSITIONAL_ONLY):
            continue
        tp = hints.get(name, p.annotation if not isinstance(p.annotation, str) else inspect.Parameter.empty)
        if tp is inspect.Parameter.empty:
            tp = type(p.default) if p.default not in (None, inspect.Parameter.empty) else str
        declared[name] = tp
    return declared, takes_more


def declared_params(factory: Callable[..., Any]) -> dict[str, Any]:
    """``{name: type}`` of what a spec may set on ``factory`` (its keyword parameters but self/game)."""
    return dict(_declared(factory)[0])


def bind(factory: Callable[..., Any], values: Mapping[str, Any], what: str) -> dict[str, Any]:
    """``values`` typed for ``factory``; an unknown key or a bad value is one line naming ``what``.

    A factory with ``**kwargs`` passes keys it does not name on unchanged (to whatever it forwards to)."""
    declared, takes_more = _declared(factory)
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key not in declared:
            if takes_more:
                out[key] = value
                continue
            known = ", ".join(declared) or "none"
            raise TdplayError(f"{what}: unknown parameter {key!r}; known parameters: {known}")
        try:
            out[key] = coerce(value, declared[key])
        except (ValueError, TypeError):
            raise TdplayError(f"{what}: {key}={value!r} is not {expected(declared[key])}") from None
        except TdplayError as e:          # a nested spec that does not parse
            raise TdplayError(f"{what}: {key}: {e}") from None
    return out


F = TypeVar("F", bound=Callable[..., Any])


def typed_params(what: str) -> Callable[[F], F]:
    """Decorate a factory so that its keyword arguments are typed by its own signature (``bind``):
    a spec's strings and typed values alike, with one-line errors naming ``what``."""
    def wrap(factory: F) -> F:
        @functools.wraps(factory)
        def call(*args: Any, **kwargs: Any) -> Any:
            return factory(*args, **bind(factory, kwargs, what))
        return typing.cast(F, call)
    return wrap


def current_names(config: Mapping[str, Any]) -> dict[str, Any]:
    """A saved config with its renamed keys under their current names (``lambda`` -> ``lam``)."""
    out = {}
    for key, value in config.items():
        new = OLD_NAMES.get(key, key)
        if new in config and new != key:
            continue                      # both names saved: the current one wins
        out[new] = value
    return out


def coerce_settings(factory: Callable[..., Any], settings: Mapping[str, Any]) -> dict[str, Any]:
    """A learner's ``--set key=value`` settings typed by ``factory``'s signature (``bind``): one line for an
    unknown setting, listing the known ones, or for a value of the wrong type."""
    game = getattr(factory, "game_name", "")
    return bind(factory, settings, f"{game} learner setting".strip())
