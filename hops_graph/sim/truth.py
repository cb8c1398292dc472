"""The simulator's ground truth: what really happened, in the scene frame W, on the body clock.

:class:`Truth` is the interface between the two halves of the simulator: the scenario builders
(:mod:`hops_graph.sim.scenarios`, :mod:`hops_graph.sim.motion`) produce it, and the sensor models
(:mod:`hops_graph.sim.sensors`) turn it into a capture.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.capture import ContactInterval, Hinge, ObjectModel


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
