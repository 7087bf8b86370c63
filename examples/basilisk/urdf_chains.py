"""The Basilisk multibody of a URDF like models/sms20.urdf: a free base (the hub) behind six
virtual joints, and serial chains of revolute joints hanging from it (one
spinningBodyNDOFStateEffector per chain, one spinning body per joint).

Per joint (URDF -> Basilisk spinning body S, parent P: the hub's B for the first body of a
chain, the previous body's S otherwise): the joint origin xyz -> r_SP_P; its rpy rotation R_PS
(the child frame's axes in the parent's) -> dcm_S0P = R_PS^T; the axis -> sHat_S; the child
link's mass, CoM (inertial origin) -> r_ScS_S and inertia about the CoM -> ISPntSc_S (the
inertial frame's rpy must be zero: principal axes along the link frame, as the model's README
says of sms20.urdf). The hub: the base link's mass, CoM offset -> r_BcB_B, inertia ->
IHubPntBc_B.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

VIRTUAL = ("base_px", "base_py", "base_pz", "base_rx", "base_ry", "base_rz")


@dataclass
class Body:
    joint: str
    r_sp_p: np.ndarray
    dcm_s0p: np.ndarray
    s_hat: np.ndarray
    mass: float
    r_scs_s: np.ndarray
    inertia: np.ndarray


@dataclass
class Multibody:
    base_mass: float
    base_com: np.ndarray
    base_inertia: np.ndarray
    chains: list[list[Body]]


def _vec(text: str | None) -> np.ndarray:
    return np.array([float(v) for v in (text or "0 0 0").split()])


def _rpy(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    origin = inertial.find("origin")
    if origin is not None and np.any(_vec(origin.get("rpy")) != 0):
        raise ValueError(f"link '{link.get('name')}': inertial rpy must be zero")
    i = inertial.find("inertia").attrib
    inertia = np.array(
        [
            [float(i["ixx"]), float(i.get("ixy", 0)), float(i.get("ixz", 0))],
            [float(i.get("ixy", 0)), float(i["iyy"]), float(i.get("iyz", 0))],
            [float(i.get("ixz", 0)), float(i.get("iyz", 0)), float(i["izz"])],
        ]
    )
    com = _vec(origin.get("xyz")) if origin is not None else np.zeros(3)
    return float(inertial.find("mass").get("value")), com, inertia


def load(path: str | Path) -> Multibody:
    root = ET.parse(path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = root.findall("joint")
    by_parent: dict[str, list[ET.Element]] = {}
    for j in joints:
        by_parent.setdefault(j.find("parent").get("link"), []).append(j)
    base = next(j.find("child").get("link") for j in joints if j.get("name") == VIRTUAL[-1])
    mass, com, inertia = _inertial(links[base])
    chains = []
    for first in by_parent.get(base, []):
        chain, j = [], first
        while j is not None:
            if j.get("type") not in ("revolute", "continuous"):
                break
            child = j.find("child").get("link")
            origin = j.find("origin")
            m, c, i = _inertial(links[child])
            chain.append(
                Body(
                    joint=j.get("name"),
                    r_sp_p=_vec(origin.get("xyz") if origin is not None else None),
                    dcm_s0p=_rpy(_vec(origin.get("rpy") if origin is not None else None)).T,
                    s_hat=_vec(j.find("axis").get("xyz")),
                    mass=m,
                    r_scs_s=c,
                    inertia=i,
                )
            )
            nxt = [k for k in by_parent.get(child, []) if k.get("type") in ("revolute", "continuous")]
            j = nxt[0] if nxt else None
        chains.append(chain)
    return Multibody(mass, com, inertia, chains)
