"""A seeded fuzz corpus of URDF mutants (issue 14): each ends in a loaded arm or a typed
TwoLinkError, with no bare exception and no warning but the package's own.

The mutator works on the bundled ``urdf/two_link.urdf`` and on example-robot-data arms, at three
levels: the element tree (delete, duplicate, swap attributes, inject NaN, inf, huge, tiny and
malformed numbers, retype joints, rename elements, cycles, duplicate names, long chains), the
text (truncations, deep nesting, entity declarations, stray characters) and the bytes (wrong or
mismatched encodings, stray bytes, byte-order marks), given as text, bytes or a file. The
existing test in ``test_urdf_check.py`` (random attribute values on two URDFs) is the narrower
ancestor; this one adds the structure, text, byte and argument levels.
"""

from __future__ import annotations

import copy
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from twolink_pin import Arm
from twolink_pin.exceptions import TwoLinkError, TwoLinkWarning
from twolink_pin.model.resources import bundled_urdf_path

SEED = 20261214
N_MUTANTS = 360

#: example-robot-data arms and the joints they need locked
ROBOTS = {"double_pendulum_continuous": (), "ur5_robot": (), "z1": (), "so100": (),
          "panda": ("panda_finger_joint1", "panda_finger_joint2")}  # fmt: skip

NUMBERS = ["nan", "-nan", "inf", "-inf", "1e200", "-1e200", "1e308", "-1e308", "1e-320", "0",
           "-0", "-1", "1e400", "", " ", "abc", "1 2", "1,2,3", "0x10", "1e", "9" * 400,
           "1e-300 1e-300 1e-300", "1e300 1e300 1e300", "0 0 0", "NaN NaN NaN", "\u0661",
           "1_000", "+.5", "7" * 5000]  # fmt: skip
WORDS = ["", "revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical",
         "base_link", "link1", "world", "joint1", "a" * 300, "\u00e9\u00e8", "x y"]  # fmt: skip


def _bases() -> dict[str, tuple[str, tuple[str, ...]]]:
    from twolink_pin.model.example_robots import example_robot_urdf

    out = {"two_link": (bundled_urdf_path().read_text(encoding="utf-8"), ())}
    for name, locked in ROBOTS.items():
        out[name] = (example_robot_urdf(name).read_text(encoding="utf-8"), locked)
    return out


# ------------------------------------------------------------------ tree mutations
def _pick(rng: np.random.Generator, items: list[Any]) -> Any:
    return items[int(rng.integers(len(items)))]


def _parents(root: ET.Element) -> dict[ET.Element, ET.Element]:
    return {child: parent for parent in root.iter() for child in parent}


def _delete(root: ET.Element, rng: np.random.Generator) -> str:
    parents = _parents(root)
    el = _pick(rng, list(parents))
    parents[el].remove(el)
    return f"delete <{el.tag}>"


def _duplicate(root: ET.Element, rng: np.random.Generator) -> str:
    parents = _parents(root)
    el = _pick(rng, list(parents))
    parents[el].append(copy.deepcopy(el))
    return f"duplicate <{el.tag}>"


def _swap_attributes(root: ET.Element, rng: np.random.Generator) -> str:
    with_attrs = [el for el in root.iter() if el.attrib]
    a, b = _pick(rng, with_attrs), _pick(rng, with_attrs)
    ka, kb = _pick(rng, list(a.attrib)), _pick(rng, list(b.attrib))
    va, vb = a.attrib[ka], b.attrib[kb]
    a.set(ka, vb)
    b.set(kb, va)
    return f"swap <{a.tag} {ka}> and <{b.tag} {kb}>"


def _inject_number(root: ET.Element, rng: np.random.Generator) -> str:
    numeric = [el for el in root.iter() if el.tag in ("origin", "axis", "mass", "inertia",
               "limit", "dynamics", "box", "cylinder", "sphere", "mesh", "color")]  # fmt: skip
    el = _pick(rng, numeric)
    if not el.attrib:
        el.set("xyz", "1 2 3")
    key = _pick(rng, list(el.attrib))
    value = _pick(rng, NUMBERS)
    if rng.random() < 0.4 and len(el.attrib[key].split()) == 3:  # one coordinate only
        parts = el.attrib[key].split()
        parts[int(rng.integers(3))] = value or "0"
        value = " ".join(parts)
    el.set(key, value)
    return f"<{el.tag} {key}={value[:20]!r}>"


def _retype(root: ET.Element, rng: np.random.Generator) -> str:
    joint = _pick(rng, root.findall("joint"))
    value = _pick(rng, WORDS)
    joint.set("type", value)
    return f"joint type {value[:20]!r}"


def _rename(root: ET.Element, rng: np.random.Generator) -> str:
    kind = _pick(rng, ["link", "joint"])
    elements = root.findall(kind)
    el = _pick(rng, elements)
    value = _pick(rng, [e.get("name") or "" for e in elements] + WORDS)  # duplicates, odd names
    el.set("name", value)
    return f"rename {kind} to {value[:20]!r}"


def _retag(root: ET.Element, rng: np.random.Generator) -> str:
    el = _pick(rng, list(root.iter()))
    old = el.tag
    el.tag = _pick(rng, ["link", "joint", "robot", "inertial", "limit", "origin", "x"])
    return f"retag <{old}> as <{el.tag}>"


def _cycle(root: ET.Element, rng: np.random.Generator) -> str:
    joints = root.findall("joint")
    joint = _pick(rng, joints)
    links = [link.get("name") for link in root.findall("link")]
    target = _pick(rng, ["child", "parent"])
    el = joint.find(target)
    link = _pick(rng, [links[0], *links])  # often the root: a cycle through it
    if el is not None:
        el.set("link", str(link))
    return f"joint {joint.get('name')!r} {target} -> {link!r}"


def _long_chain(root: ET.Element, rng: np.random.Generator) -> str:
    n = int(_pick(rng, [30, 101, 150, 600]))
    last = root.findall("link")[-1].get("name")
    for i in range(n):
        link = ET.SubElement(root, "link", name=f"fz_l{i}")
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", value="0.1")
        ET.SubElement(inertial, "inertia", ixx="1e-4", ixy="0", ixz="0", iyy="1e-4", iyz="0",
                      izz="1e-4")  # fmt: skip
        joint = ET.SubElement(root, "joint", name=f"fz_j{i}", type="revolute")
        ET.SubElement(joint, "parent", link=str(last if i == 0 else f"fz_l{i - 1}"))
        ET.SubElement(joint, "child", link=f"fz_l{i}")
        ET.SubElement(joint, "origin", xyz="0.01 0 0")
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(joint, "limit", lower="-1", upper="1", effort="1", velocity="1")
    return f"chain of {n} more joints"


TREE: list[Callable[[ET.Element, np.random.Generator], str]] = [
    _delete, _duplicate, _swap_attributes, _inject_number, _inject_number, _inject_number,
    _retype, _rename, _retag, _cycle, _long_chain,
]  # fmt: skip


# ------------------------------------------------------------------ text and byte mutations
def _text_mutation(text: str, rng: np.random.Generator) -> tuple[str, str | bytes]:
    kind = int(rng.integers(6))
    if kind == 0:
        cut = int(rng.integers(1, len(text)))
        return f"truncated at {cut}", text[:cut]
    if kind == 1:
        depth = int(_pick(rng, [50, 99, 120, 2000, 5000]))
        nest = "<g>" * depth + "</g>" * depth
        return f"nested {depth} deep", text.replace("</robot>", f"<link name='deep'>{nest}</link>"
                                                     "</robot>")  # fmt: skip
    if kind == 2:
        entity = _pick(rng, [
            '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
            '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">'
            '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;">]>',
        ])  # fmt: skip
        body = text.split("?>", 1)[-1].replace('name="', 'name="&x;&d;', 1)
        return "entity declarations", entity + body
    if kind == 3:
        pos = int(rng.integers(len(text)))
        char = _pick(rng, ["\x00", "\x01", "\udcff", "\ud800", "\ufffe", "<", "&", "\ufeff"])
        return f"char {char!r} at {pos}", text[:pos] + char + text[pos:]
    if kind == 4:
        return "leading BOM and space", "\ufeff  \n" + text
    body = text.split("?>", 1)[-1] if text.lstrip().startswith("<?xml") else text
    variant = int(rng.integers(7))
    if variant == 0:  # declared UTF-16, written as UTF-8
        return "UTF-16 declared, UTF-8 bytes", ('<?xml version="1.0" encoding="UTF-16"?>' + body
                                                ).encode()  # fmt: skip
    if variant == 1:
        data = ('<?xml version="1.0" encoding="UTF-16"?>' + body).encode("utf-16")
        return "UTF-16 with BOM", data
    if variant == 2:
        data = ('<?xml version="1.0" encoding="ISO-8859-1"?>' + body.replace(
            'name="', 'name="\u00e9', 1)).encode("latin-1")  # fmt: skip
        return "ISO-8859-1", data
    if variant == 3:
        data = body.encode()
        pos = int(rng.integers(len(data)))
        return f"stray byte at {pos}", data[:pos] + bytes([int(rng.integers(128, 256))]) + data[
            pos:
        ]
    if variant == 4:
        data = ('<?xml version="1.0" encoding="UTF-16"?>' + body).encode("utf-16-le")
        return "UTF-16 LE, odd length", data[:-1]
    if variant == 5:
        return "unknown encoding", ('<?xml version="1.0" encoding="x-none"?>' + body).encode()
    return "UTF-32", ('<?xml version="1.0" encoding="UTF-32"?>' + body).encode("utf-32")


# ------------------------------------------------------------------ the corpus
def _corpus(n: int = N_MUTANTS) -> list[tuple[str, str | bytes, dict[str, Any]]]:
    """``n`` mutants ``(label, source, from_urdf keyword arguments)``, from :data:`SEED`."""
    rng = np.random.default_rng(SEED)
    bases = _bases()
    names = sorted(bases)
    out: list[tuple[str, str | bytes, dict[str, Any]]] = []
    for i in range(n):
        base = names[i % len(names)]
        text, locked = bases[base]
        kwargs: dict[str, Any] = {"locked_joints": list(locked) or None}
        level = rng.random()
        if level < 0.6:  # the element tree
            root = ET.fromstring(text)
            what = [_pick(rng, TREE)(root, rng) for _ in range(int(rng.integers(1, 4)))]
            source: str | bytes = ET.tostring(root, encoding="unicode")
            label = "; ".join(what)
        elif level < 0.9:  # the text or its bytes
            label, source = _text_mutation(text, rng)
        else:  # the other arguments
            source = text
            key = _pick(rng, ["g", "damping", "locked_joints"])
            value = _pick(rng, {
                "g": [-1.0, np.nan, 1e300, "9.8", None, 1e6, [9.8]],
                "damping": [[np.nan, 0.0], [1e308] * 7, [-1.0] * 7, "0", [[0.0]], 1e-3,
                            [1 + 1j] * 7],
                "locked_joints": ["nope", [3], {"x": 1.0}, 5, ["joint1"] * 2],
            }[key])  # fmt: skip
            kwargs[key] = value
            label = f"{key}={value!r}"[:60]
        out.append((f"#{i} {base}: {label}", source, kwargs))
    return out


def _load(source: str | bytes, kwargs: dict[str, Any], tmp: Path, as_file: bool) -> Arm:
    if as_file:
        path = tmp / "mutant.urdf"
        path.write_bytes(source if isinstance(source, bytes) else source.encode("utf-8", "replace"))
        return Arm.from_urdf(path, **kwargs)
    return Arm.from_urdf(source, **kwargs)


def test_every_mutant_loads_or_raises_a_typed_error(tmp_path: Path) -> None:
    corpus = _corpus()
    assert len(corpus) >= 300
    outcomes: Counter[str] = Counter()
    failures: list[str] = []
    rng = np.random.default_rng(SEED + 1)
    for label, source, kwargs in corpus:
        as_file = isinstance(source, bytes) or rng.random() < 0.3
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                arm = _load(source, kwargs, tmp_path, as_file)
                q = np.zeros(arm.nv)
                a_mat, b_mat = arm.linearize(q)
                acc = arm.forward_dynamics(q, np.ones(arm.nv), np.ones(arm.nv))
                if not (np.isfinite(a_mat).all() and np.isfinite(b_mat).all()
                        and np.isfinite(acc).all()):  # fmt: skip
                    failures.append(f"{label}: loaded, but non-finite dynamics")
                if label.split(": ")[0].endswith("two_link"):  # no meshes: cheap to build
                    assert (arm.visual_model is None) == (arm.visual_model_error is not None)
                outcomes["loaded"] += 1
            except TwoLinkError as exc:
                message = str(exc)
                if "Pinocchio's parser rejected it" in message or len(message) > 1500:
                    failures.append(f"{label}: {type(exc).__name__}: {message[:300]}")
                outcomes[type(exc).__name__] += 1
            except Exception as exc:  # the point of the test: none may escape
                failures.append(f"{label}: bare {type(exc).__name__}: {str(exc)[:200]}")
        leaked = [w for w in caught if not issubclass(w.category, TwoLinkWarning)]
        failures += [f"{label}: leaked {w.category.__name__}: {w.message}" for w in leaked]
    assert not failures, "\n".join(failures[:40])
    assert outcomes["loaded"] >= 30 and outcomes["ModelError"] >= 150, outcomes


def test_the_corpus_is_seeded() -> None:
    """The same seed gives the same mutants (a failure can be replayed by its label)."""
    a, b = _corpus(60), _corpus(60)
    assert [(x[0], x[1]) for x in a] == [(x[0], x[1]) for x in b]
