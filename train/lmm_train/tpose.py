"""Finding the T-poses that mocap takes start and end with (LaFAN1-style), and the frames to keep
once they are trimmed."""
from __future__ import annotations

import numpy as np

from .signals import central_difference, smooth

# In units of the arm chains' span (tpose_frames says why each value).
ARMS_APART = 0.65        # hands at least this far apart: arms out to the side
ARMS_LEVEL = 0.15        # hands' heights within this of each other
HELD_LEVEL = 0.1         # ... and within this while held mid-take
ARMS_SPREAD = 0.5        # arms still out while lowering (a walk's hands are 0.3-0.4 apart)
UPRIGHT = 0.5            # the arms' meeting joint this share of the torso above the hips: standing
HELD_SPEED = 0.5         # m/s: hands slower than this are held
SPEED_SIGMA_S = 0.1      # the hands' speed smoothed by a Gaussian of this sigma (about a 0.2 s average)
HOLD_S = 0.5             # a T-pose mid-take is held at least this long
EDGE_S = 2.0             # a T-pose block counts when it starts (ends) this close to the clip's edge
GAP_S = 0.2              # breaks up to this long do not end a T-pose block
MARGIN_S = 0.25          # trimmed after (before) the arms come down (go up)


def path_up(parents, joint: int, ancestor: int = -1) -> list:
    """The joints from `joint` up to, not including, `ancestor` (all the way up by default)."""
    out = []
    while joint >= 0 and joint != ancestor:
        out.append(joint)
        joint = parents[joint]
    return out


def arm_chains(parents, roles: dict) -> tuple:
    """(left chain, right chain, their common ancestor): the joints from each hand up to, not
    including, the joint where the two arms meet (LaFAN1: Spine2)."""
    al, ar = path_up(parents, roles["left_hand"]), path_up(parents, roles["right_hand"])
    common = next(j for j in al if j in ar)
    return al[:al.index(common)], ar[:ar.index(common)], common


def arm_measures(gpos: np.ndarray, parents, roles: dict, fps: float) -> tuple:
    """Per frame, in units of the arm chains' span: how far apart the hands are, how far their
    heights differ, how far above the joint where the arms meet they are; and the faster hand's
    speed (m/s, averaged over about 0.2 s: SPEED_SIGMA_S). None when there are no hands."""
    if "left_hand" not in roles or "right_hand" not in roles or len(gpos) < 3:
        return None
    cl, cr, common = arm_chains(parents, roles)
    span = sum(float(np.linalg.norm(gpos[0, j] - gpos[0, parents[j]])) for j in cl + cr)
    if span <= 1e-6:
        return None
    lh, rh = roles["left_hand"], roles["right_hand"]
    apart = np.linalg.norm(gpos[:, lh] - gpos[:, rh], axis=-1) / span
    level = np.abs(gpos[:, lh, 1] - gpos[:, rh, 1]) / span
    height = (0.5 * (gpos[:, lh, 1] + gpos[:, rh, 1]) - gpos[:, common, 1]) / span
    speed = np.linalg.norm(central_difference(gpos[:, [lh, rh]], fps), axis=-1).max(axis=-1)
    return apart, level, height, smooth(speed, SPEED_SIGMA_S * fps)


def tpose_frames(gpos: np.ndarray, parents, roles: dict, fps: float) -> np.ndarray:
    """Per frame, whether the character is in a T-pose: both arms out to the side (hands at least
    0.65 of the arm chains' span apart), level (the hands within 0.15 span of each other's height
    and above the joint the arms meet at, where a walk's hands hang 0.2 span below it), and held
    (standing, strictly level, the hands slower than 0.5 m/s over a 0.2 s average, for at least
    half a second) unless the take starts or ends in the pose (some LaFAN1 takes stop while the
    arms are still rising). No one test alone is safe: LaFAN1's T-poses span 0.74-0.82 of the
    chain, but arms spread in action reach 0.79 too, while moving or lying on the floor."""
    n = len(gpos)
    m = arm_measures(gpos, parents, roles, fps)
    if m is None:
        return np.zeros(n, bool)
    apart, level, height, speed = m
    arms = (apart > ARMS_APART) & (level < ARMS_LEVEL) & (height > 0.0)
    # Held mid-take, a T-pose is also standing (the arms' meeting joint well above the hips: not
    # LaFAN1's arms spread on the floor in fallAndGetUp) and strictly level (held T-poses stay
    # within 0.08; a balance on obstacles3 holds its arms out 0.13-0.19 off level).
    hips, common = roles["hips"], arm_chains(parents, roles)[2]
    torso = sum(float(np.linalg.norm(gpos[0, j] - gpos[0, parents[j]])) for j in path_up(parents, common, hips))
    upright = gpos[:, common, 1] - gpos[:, hips, 1] > UPRIGHT * torso
    still = arms & (level < HELD_LEVEL) & upright & (speed < HELD_SPEED)
    out = np.zeros(n, bool)
    hold = max(1, int(round(HOLD_S * fps)))
    for flags, edge_ok in ((still, False), (arms, True)):
        f = 0
        while f < n:
            if not flags[f]:
                f += 1
                continue
            g = f
            while g < n and flags[g]:
                g += 1
            if (g - f >= hold and not edge_ok) or (edge_ok and (f == 0 or g == n)):
                out[f:g] = True
            f = g
    return out


def tpose_trim(gpos: np.ndarray, parents, roles: dict, fps: float, margin_s: float = MARGIN_S) -> tuple:
    """Frames [start, end) left after removing the T-poses that LaFAN1-style takes start and end
    with (tpose_frames), the frames after (before) each while the actor lowers (raises) the arms
    (hands still more than half the span apart; a walk's are 0.3-0.4 apart), and `margin_s`
    more. A T-pose block counts when it starts (ends) within 2 s of the clip's edge. A fixed
    second of margin, as before, trimmed the last steps of the walk into the closing T-pose."""
    n = len(gpos)
    tpose = tpose_frames(gpos, parents, roles, fps)
    m = arm_measures(gpos, parents, roles, fps)
    spread = m[0] > ARMS_SPREAD if m is not None else np.zeros(n, bool)
    margin = int(round(margin_s * fps))
    limit = int(round(EDGE_S * fps))
    max_gap = int(round(GAP_S * fps))

    def run_length(flags):
        hits = np.nonzero(flags)[0]
        if not hits.size or hits[0] > limit:
            return 0
        end, gap = hits[0], 0
        for f in range(hits[0], len(flags)):
            if flags[f]:
                end, gap = f, 0
            else:
                gap += 1
                if gap > max_gap:
                    break
        return end + 1

    def lowering(start, flags):  # frames from `start` on while the arms are still out
        f = start
        while f < len(flags) and flags[f]:
            f += 1
        return f

    head = run_length(tpose[: n // 4])
    tail = run_length(tpose[::-1][: n // 4])
    head = lowering(head, spread) if head else 0
    tail = lowering(tail, spread[::-1]) if tail else 0
    start = min(head + margin, n // 4) if head else 0
    end = max(n - tail - margin, n - n // 4) if tail else n
    return start, end
