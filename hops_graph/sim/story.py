"""The story of a procedural scenario: interactions and episodes on the walker's timeline, and its truth.

:class:`Story` extends :class:`~hops_graph.sim.walks.Walker` with the designed interactions
(a chair pull or table push, :meth:`Story.design_drag`; a door opening, :meth:`Story.design_door`),
episodes that perform them and undo them the next time (each followed by a look back at the
object), and :meth:`Story.truth`, which turns the timeline into a
:class:`~hops_graph.sim.truth.Truth`.
"""
from __future__ import annotations

import logging

import numpy as np

from ..core.capture import ContactInterval
from ..core.geometry import make_pose, rot_z, transform_points, yaw_of
from ..errors import ConfigError
from .interactions import Interaction, SimObject, arm_length, assemble, rigid_drag, standoff
from .motion import HANDS, LABELS, Channels, posture_shoulders, synthesize_body
from .scenario_config import ScenarioConfig
from .scene import ObjectSpec, Room, room_points
from .truth import ContactTruth, ObjectTruth, Truth, check_contacts
from .walks import Walker

log = logging.getLogger(__name__)


class Story(Walker):
    """A :class:`~hops_graph.sim.walks.Walker` that also performs interactions and keeps their contacts."""

    def __init__(self, name: str, cfg: ScenarioConfig, rng: np.random.Generator, room: Room,
                 objects: dict[str, SimObject], start_xy, start_heading: float):
        super().__init__(name, cfg, rng, room, objects, start_xy, start_heading)
        self.contacts: list[tuple[int, int, Interaction]] = []
        self.interactions: list[dict] = []
        self.forward: dict[str, Interaction] = {}

    def interact(self, inter: Interaction) -> None:
        """Walk to the interaction's start pose (looking at the object), then perform it."""
        obj = self.objects[inter.object]
        xy0, h0 = inter.start
        self.walk_to(xy0, h0, look=obj.look_point())
        k = self.n
        self._append(inter.channels, *inter.end, poses={inter.object: inter.poses})
        self.contacts.append((k + inter.k0, k + inter.k1, inter))
        self.interactions.append({"object": inter.object, "kind": inter.kind, "hands": inter.hands,
                                  "frames": [k + inter.k0, k + inter.k1]})


    # -- interactions
    def _clear_sweep(self, inter: Interaction, min_carrier: float = 0.3) -> bool:
        """The carrier and the object's outline keep clear of everything else during the move."""
        cm = self.cmap(exclude=inter.object)
        ch = inter.channels
        if cm.clearance(ch.xy).min() < min_carrier:
            return False
        spec = self.objects[inter.object].spec
        outline = spec.outline()
        for T in inter.poses[:: max(1, len(inter.poses) // 40)]:
            q = transform_points(T, np.column_stack([outline, np.zeros(len(outline))]))[:, :2]
            if cm.clearance(q).min() < 0.05:
                return False
        return True

    def design_drag(self, name: str, kind: str) -> Interaction:
        """A new chair pull (walking backwards) or table push (forwards) from the object's current pose."""
        obj = self.objects[name]
        spec = obj.spec
        cfg = self.cfg
        if spec.kind == "chair":
            lean, y_c, direction = 0.35, 0.0, -1.0
        else:
            lean, y_c, direction = 0.7, None, 1.0
        if y_c is None:  # one hand: its shoulder 3 cm outside the contact point
            role, p = next(iter(spec.contacts.items()))
            s = posture_shoulders(self.skel, lean, 0.0)[HANDS.index(role)]
            y_c = float(p[1] - s[1] + (0.03 if s[1] < 0 else -0.03))
        ratio = cfg.arm_reach_ratio if spec.kind == "chair" else max(cfg.arm_reach_ratio, 0.9)
        x_c, crouch = standoff(self.skel, spec.contacts, y_c, lean, ratio, scenario=self.name)
        carrier_obj = np.array([x_c, y_c])
        best = None
        for attempt in range(40):
            if spec.kind == "chair":
                turn = np.deg2rad(self.rng.uniform(*cfg.chair_turn_deg)) * self.rng.choice([-1.0, 1.0])
                length = self.rng.uniform(1.5, 2.1)
            else:
                turn = np.deg2rad(self.rng.uniform(3.0, 8.0)) * self.rng.choice([-1.0, 1.0])
                length = self.rng.uniform(0.9, 1.3)
            inter = rigid_drag(cfg, obj, kind, spec.contacts, carrier_obj, turn, length, direction, lean, crouch)
            if self._clear_sweep(inter):
                return inter
            best = best or inter
        log.warning("%s: no collision-free drag of '%s' found; using a colliding one", self.name, name)
        return best

    def design_door(self, name: str) -> Interaction:
        """Pushing the door open with the right hand on the lever, stepping into the doorway."""
        obj = self.objects[name]
        cfg = self.cfg
        p = obj.spec.contacts["right_hand"]
        hinge = obj.pose[:3, 3].copy()
        yaw_c = float(yaw_of(obj.pose[:3, :3]))
        lean = 0.1
        ratio = max(cfg.arm_reach_ratio, 0.9)
        L = arm_length(self.skel)
        best, best_score = None, -np.inf
        for attempt in range(12):
            theta = np.deg2rad(self.rng.uniform(*cfg.door_open_deg))
            b0 = -0.20
            b1 = [-0.18, -0.12, -0.24, -0.06][attempt % 4]
            turn = theta * [0.7, 0.55, 0.85][(attempt // 4) % 3]
            for crouch in np.arange(0.0, 0.2501, 0.01):
                S = posture_shoulders(self.skel, lean, float(crouch))[1]
                rem = (ratio * L) ** 2 - (p[2] - S[2]) ** 2 - max(abs(b0 - S[1]), abs(b1 - S[1])) ** 2
                if rem >= 0.2 ** 2:
                    break
            else:
                raise ConfigError(f"scenario '{self.name}': the door lever at {p[2]:.2f} m is out of reach")

            def handle_offset(s, b0=b0, b1=b1, crouch=crouch):
                S = posture_shoulders(self.skel, lean, float(crouch))[1]
                b = b0 + (b1 - b0) * s
                a = S[0] + np.sqrt((ratio * L) ** 2 - (b - S[1]) ** 2 - (p[2] - S[2]) ** 2)
                return np.column_stack([a, b])

            def pose_fn(s, theta=theta):
                return make_pose(rot_z(yaw_c + theta * s), np.broadcast_to(hinge, (len(s), 3)))

            def carrier_fn(s, theta=theta, turn=turn, handle_offset=handle_offset):
                h = (yaw_c + np.pi / 2) + turn * s
                hx = transform_points(pose_fn(s), p)[:, :2]
                o = handle_offset(s)
                c, si = np.cos(h), np.sin(h)
                return hx - np.column_stack([c * o[:, 0] - si * o[:, 1], si * o[:, 0] + c * o[:, 1]]), h

            n_move = int(round(np.rad2deg(theta) / cfg.door_speed_dps * cfg.rate_hz))
            inter = assemble(cfg, obj, "open", obj.spec.contacts, n_move, carrier_fn, pose_fn, lean, crouch)
            score = self._door_score(inter, obj.spec)
            if score >= 0.0:
                return inter
            if score > best_score:
                best, best_score = inter, score
        log.warning("%s: door opening comes %.2f m too close to the door or walls", self.name, -best_score)
        return best

    def _door_score(self, inter: Interaction, spec: ObjectSpec) -> float:
        """Smallest margin (m) of the carrier against walls (0.22 m) and the door leaf (0.22 m)."""
        cm = self.cmap(exclude=inter.object)
        xy = inter.channels.xy
        m_wall = float(cm.clearance(xy).min()) - 0.22
        leaf = next(b for b in spec.parts if b.name == "leaf")
        x0, x1 = leaf.center[0] - leaf.size[0] / 2, leaf.center[0] + leaf.size[0] / 2
        # distance from the carrier to the leaf segment, in the door frame
        loc = transform_points(np.linalg.inv(inter.poses), np.column_stack([xy, np.zeros(len(xy))]))
        dx = np.clip(loc[:, 0], x0, x1) - loc[:, 0]
        d = np.hypot(dx, loc[:, 1]) - leaf.size[1] / 2
        return min(m_wall, float(d.min()) - 0.22)

    # -- episodes
    def drag_episode(self, name: str, side: int | None = None) -> None:
        """Pull the chair (or push the table) to a new place, or back where the last drag began."""
        if name in self.forward:
            inter = self.forward.pop(name).reversed("push" if self.objects[name].spec.kind == "chair" else "pull")
        else:
            kind = "pull" if self.objects[name].spec.kind == "chair" else "push"
            inter = self.design_drag(name, kind)
            self.forward[name] = inter
        self.interact(inter)
        self.look_back(name, side)

    def door_episode(self, name: str) -> None:
        """Open the door and walk through (looking back from the bedroom), or close it again."""
        if name in self.forward:
            inter = self.forward.pop(name).reversed("close")
            self.interact(inter)
            self.look_back(name, side=0)
        else:
            inter = self.design_door(name)
            self.forward[name] = inter
            self.interact(inter)
            self.look_back(name, side=1)

    # -- the truth
    def truth(self, seed: int, scene_rng: np.random.Generator) -> Truth:
        cfg = self.cfg
        ch = Channels.concat(self.chunks)
        N = len(ch)
        t = np.arange(N) / cfg.rate_hz
        body = synthesize_body(self.skel, ch, cfg.rate_hz)
        objects = {}
        for name, obj in self.objects.items():
            T = np.concatenate([c if isinstance(c, np.ndarray) else np.broadcast_to(c[0], (c[1], 4, 4))
                                for c in self.obj_chunks[name]], axis=0)
            objects[name] = ObjectTruth(name, obj.motion, obj.spec.model(), np.ascontiguousarray(T), obj.hinge)
        contacts = []
        for k0, k1, inter in self.contacts:
            iv = ContactInterval(inter.object, float(t[k0]), float(t[k1]), inter.hands)
            contacts.append(ContactTruth(iv, {r: np.asarray(p, np.float64).copy() for r, p in inter.p_object_contact.items()}))
        truth = Truth(name=self.name, t=t, joint_names=self.skel.joint_names, parents=self.skel.parents.copy(),
                      offsets=self.skel.offsets.copy(), roles=dict(self.skel.roles), local_rotvec=body.local_rotvec,
                      root_translation=body.root_translation, objects=objects, contacts=contacts,
                      scene_points=room_points(self.room, cfg.scene_point_spacing_m, scene_rng))
        truth.extra = {
            "scenario": self.name, "seed": int(seed), "generator": "procedural",
            "body_height_m": cfg.body_height_m, "walk_speed_mps": cfg.walk_speed_mps,
            "segments": label_segments(ch.label, t),
            "interactions": [dict(d, start=float(t[d["frames"][0]]), end=float(t[d["frames"][1]]))
                             for d in self.interactions],
            "room": self.room.to_dict(),
        }
        check_contacts(truth)
        return truth


def label_segments(label: np.ndarray, t: np.ndarray) -> list[dict]:
    """Runs of equal labels as ``{"kind", "start", "end"}`` (s, first and last frame of the run)."""
    if len(label) == 0:
        return []
    cut = np.flatnonzero(np.diff(label)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut - 1, [len(label) - 1]])
    return [{"kind": LABELS[int(label[a])], "start": float(t[a]), "end": float(t[b])} for a, b in zip(starts, ends)]

