"""Seats: which face of a frame a mapper maps, held from frame to frame (config `face`).

A tracker numbers faces (track ids) but hands out a new number whenever it loses a face and
finds it again, so two performers on two avatars need more than an id. A seat keeps its
performer by the track while it lasts and, once it is lost, takes a face again:

- `left` / `right`: first a face in that half of the frame (the leftmost / rightmost of them);
  then it follows that face wherever it goes, across the other performer too.
- `largest`: first the largest face; then it follows that one (a bystander who comes nearer
  does not take over).
- after a loss a seat takes only a *new* face (a track id it did not see beside its own, so it
  never takes the other seat's performer), preferring one near where its performer was last
  seen (a performer comes back where they left); no such face: it waits (face=False).
- `first` (the first face of the frame) and a number (that track id) hold nothing.

Positions come from the face's box (meta["box"], pixels; the regressor node adds the box of
the landmarks it read) and the frame's width (Expression.image_size).
"""

from __future__ import annotations

from facegraph.values.face import Expression, FaceExpression

SEATS = ("largest", "left", "right")
NEAR = 0.25            # of the frame's width: a new face this near the last position is the performer back
FORGET_FRAMES = 300    # a face not seen beside the seat's own for this many frames is forgotten


def face_size(face: FaceExpression) -> float:
    """A size to rank faces by for `largest` (bigger = nearer the camera)."""
    box = face.meta.get("box") if face.meta else None
    if box is not None:
        x0, y0, x1, y1 = (float(v) for v in box)
        return max(0.0, x1 - x0) * max(0.0, y1 - y0)
    scale = face.meta.get("scale") if face.meta else None
    if scale is not None:
        return float(scale)
    if face.pose is not None:
        return 1.0 / (1e-6 + abs(float(face.pose.translation[2])))
    return 0.0


def centre_x(face: FaceExpression, width: float) -> float:
    """The face's horizontal position as a fraction of the frame's width (0 = left edge); 0.5 when unknown."""
    box = face.meta.get("box") if face.meta else None
    if box is None or width <= 0:
        return 0.5
    return (float(box[0]) + float(box[2])) / 2.0 / width


class Seat:
    """One mapper's choice of face, kept across frames; `pick(expression)` returns this frame's face or None."""

    def __init__(self, rule: str | int):
        self.rule = rule
        self.held: int | None = None        # the track id of the performer in this seat
        self.last_x: float | None = None    # where they were last seen (fraction of the width)
        self.others: dict[int, int] = {}    # track ids seen beside the performer -> frames since

    def pick(self, expression: Expression) -> FaceExpression | None:
        faces = expression.faces
        if isinstance(self.rule, int):
            return next((f for f in faces if f.track_id == self.rule), None)
        if self.rule == "first":
            return faces[0] if faces else None
        width = float(expression.image_size[0]) if expression.image_size else 0.0
        self._age({f.track_id for f in faces})
        face = next((f for f in faces if f.track_id == self.held), None) if self.held is not None else None
        if face is None:
            face = self._take([f for f in faces if f.track_id not in self.others], width)
        if face is not None:
            self.held, self.last_x = face.track_id, centre_x(face, width)
            for other in faces:
                if other.track_id != face.track_id:
                    self.others[other.track_id] = 0
        return face

    def _take(self, new: list[FaceExpression], width: float) -> FaceExpression | None:
        """A face for an empty seat: near the performer's last place, else by the seat's rule."""
        if not new:
            return None
        if self.last_x is not None:
            near = [f for f in new if abs(centre_x(f, width) - self.last_x) <= NEAR]
            if near:
                return min(near, key=lambda f: abs(centre_x(f, width) - self.last_x))
        if self.rule == "largest":
            return max(new, key=face_size)
        if self.rule == "left":
            side = [f for f in new if centre_x(f, width) < 0.5]
            return min(side, key=lambda f: centre_x(f, width)) if side else None
        side = [f for f in new if centre_x(f, width) >= 0.5]
        return max(side, key=lambda f: centre_x(f, width)) if side else None

    def _age(self, present: set[int]) -> None:
        for track in list(self.others):
            if track in present:
                continue
            self.others[track] += 1
            if self.others[track] > FORGET_FRAMES:
                del self.others[track]
