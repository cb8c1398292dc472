"""The simulator's ground truth: what really happened, in the scene frame W, on the body clock.

:class:`Truth` is the interface between the two halves of the simulator: the scenario builders
(:mod:`hops_graph.sim.scenarios`, :mod:`hops_graph.sim.motion`) produce it, and the sensor models
(:mod:`hops_graph.sim.sensors`) turn it into a capture. :func:`check_contacts` is the builders'
common check of a truth (each contacting wrist on its contact point).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..core.capture import ContactInterval, Hinge, ObjectModel
from ..core.geometry import transform_points
from ..core.kinematics import body_fk
from ..errors import ConfigError

log = logging.getLogger(__name__)


@dataclass
class ObjectTruth:
    """One object's true motion.

    ``T_world_object`` (N,4,4) at every body frame; ``motion`` as in ``object.json``
    (``drag``, ``hinge``, ``free``, ``static``); ``model`` in the object frame (m); ``hinge``
    in W for hinged objects.
    """

    name: str
    motion: str
    model: ObjectModel
    T_world_object: np.ndarray
    hinge: Hinge | None = None


@dataclass
class ContactTruth:
    """A true contact: the interval (body clock, s) and, per contacting hand role
    (``left_hand``/``right_hand``), the contact point in the object frame ``p_object_contact`` (3,) m.
    """

    interval: ContactInterval
    p_object_contact: dict[str, np.ndarray]


@dataclass
class Truth:
    """True body motion (in W), objects, contacts and scene of one simulated capture.

    ``t`` (N,) s body clock at ``rate_hz``; ``joint_names``/``parents``/``offsets`` the skeleton
    (offsets in m); ``roles`` maps ``root``, ``head``, ``left_hand``, ``right_hand`` to joint names;
    ``local_rotvec`` (N,J,3) rad with the root's rotation relative to W; ``root_translation``
    (N,3) m in W; ``scene_points`` (P,3) m, the static scan of the room without the moving objects.
    """

    name: str
    t: np.ndarray
    joint_names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    roles: dict[str, str]
    local_rotvec: np.ndarray
    root_translation: np.ndarray
    objects: dict[str, ObjectTruth]
    contacts: list[ContactTruth]
    scene_points: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.t.shape[0])


def contact_errors(truth: Truth) -> list[np.ndarray]:
    """Per contact, the distance (m) of each contacting wrist from its contact point at every
    contact frame, (K, hands)."""
    x, _ = body_fk(truth)
    out = []
    for c in truth.contacts:
        k = (truth.t >= c.interval.start) & (truth.t <= c.interval.end)
        T = truth.objects[c.interval.object].T_world_object[k]
        errs = []
        for role, p in c.p_object_contact.items():
            j = truth.joint_names.index(truth.roles[role])
            errs.append(np.linalg.norm(x[k, j] - transform_points(T, p), axis=1))
        out.append(np.stack(errs, axis=1))
    return out


def check_contacts(truth: Truth, tol_m: float = 0.005) -> None:
    """Raise ConfigError when a contacting wrist is more than ``tol_m`` from its contact point."""
    errors = contact_errors(truth)
    for c, e in zip(truth.contacts, errors):
        if e.size and e.max() > tol_m:
            k = int(np.argmax(e.max(axis=1)))
            raise ConfigError(f"scenario '{truth.name}': the hands miss the {c.interval.object}'s contact points "
                              f"by {100 * e.max():.1f} cm (contact at {c.interval.start:.2f}-{c.interval.end:.2f} s, "
                              f"frame {k} of it): out of reach for this body")
    worst = max((float(e.max()) for e in errors if e.size), default=0.0)
    log.debug("%s: largest contact gap %.2e m", truth.name, worst)
