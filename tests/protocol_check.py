"""``follows(obj, Protocol)``: what ``isinstance`` against a runtime-checkable Protocol does not
check (it only looks for the member names): every method of the Protocol is there with the
Protocol's parameters (names, order, kinds and defaults; an implementation may add
keyword-only parameters with a default), every declared attribute has its annotated type
(where the annotation is a class), every property answers."""

from __future__ import annotations

import inspect
import typing
from typing import Any


def _members(proto: type) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in vars(proto).items():
        if k.startswith("_"):
            continue
        out[k] = v
    for k in getattr(proto, "__annotations__", {}):
        out.setdefault(k, None)
    return out


def _params(f: Any) -> list[tuple[str, Any, Any]]:
    sig = inspect.signature(f)
    return [(p.name, p.kind, p.default) for p in sig.parameters.values()]


def follows(obj: Any, proto: type) -> list[str]:
    """The differences between ``obj`` and ``proto`` (empty when it follows the Protocol)."""
    problems = []
    hints = typing.get_type_hints(proto)
    for name, member in _members(proto).items():
        if not hasattr(obj, name):
            problems.append(f"{name}: missing")
            continue
        impl = inspect.getattr_static(type(obj), name, None)
        if isinstance(member, property):
            getattr(obj, name)  # answers (raises otherwise)
        elif callable(member):
            want = _params(member)
            got = _params(impl) if impl is not None and callable(impl) else None
            if got is not None:  # compatible extensions: keyword-only with a default
                names = {w[0] for w in want}
                got = [
                    g
                    for g in got
                    if g[0] in names
                    or not (
                        g[1] is inspect.Parameter.KEYWORD_ONLY
                        and g[2] is not inspect.Parameter.empty
                    )
                ]
            if got is None:
                problems.append(f"{name}: not a method")
            elif want != got:
                problems.append(f"{name}: parameters {got} != the Protocol's {want}")
        elif name in hints and isinstance(hints[name], type):
            if not isinstance(getattr(obj, name), hints[name]):
                problems.append(f"{name}: {type(getattr(obj, name)).__name__}, not {hints[name]}")
    return problems
