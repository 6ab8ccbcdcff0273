"""No public signature names a private type (issue 13 item 4: "no private type in a public signature"): every name
in every cfpath module's ``__all__``, its parameters and return annotation, and for classes their public methods and
properties. A private type is a name starting with an underscore and a capital letter (``_Dynamics``), or anything
reached through a private module (``cfpath._motion.X``)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import cfpath

PRIVATE = re.compile(r"(?<![\w.])_[A-Z]\w*|\._[a-z]\w*\.")


def _annotations(obj) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    out = [str(p.annotation) for p in sig.parameters.values() if p.annotation is not inspect.Parameter.empty]
    if sig.return_annotation is not inspect.Signature.empty:
        out.append(str(sig.return_annotation))
    return out


def _public_members(cls) -> list[tuple[str, object]]:
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        if isinstance(member, property):
            out.append((name, member.fget))
        elif isinstance(member, (staticmethod, classmethod)):
            out.append((name, member.__func__))
        elif inspect.isfunction(member):
            out.append((name, member))
    return out


def test_no_public_signature_names_a_private_type():
    offenders = []
    for info in pkgutil.walk_packages(cfpath.__path__, "cfpath."):
        if info.name.endswith("__main__") or any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            targets = [(name, obj)]
            if inspect.isclass(obj):
                targets += [(f"{name}.{m}", f) for m, f in _public_members(obj)]
            elif not callable(obj):
                continue
            for label, target in targets:
                for text in _annotations(target):
                    if PRIVATE.search(text):
                        offenders.append(f"{info.name}.{label}: {text}")
    assert not offenders, "\n".join(sorted(set(offenders)))


def test_the_check_sees_a_private_type():
    """The pattern itself: it flags the forms it should and not public names."""
    assert PRIVATE.search("_Dynamics") and PRIVATE.search("cfpath.trajectory._motion.WindowMotion")
    assert PRIVATE.search("list[_Shortest] | None")
    assert not PRIVATE.search("WindowMotion") and not PRIVATE.search("np.ndarray") and not PRIVATE.search("Bump")
