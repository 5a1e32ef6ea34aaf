"""The animation's frames (porodolfinx.sneeze_plots.FlowPicture.frame): each frame drawn over the
picture's fixed parts is the picture a whole figure of that flow draws. No finite elements: the
flows are synthetic, on scattered points of the default section."""

import types

import numpy as np
import pytest

from porodolfinx.sneeze import Units
from porodolfinx.sneeze_config import SneezeConfig
from porodolfinx.sneeze_plots import FlowPicture
from porodolfinx.sneeze_protocol import SneezeSchedule

pytestmark = pytest.mark.fast

SPEEDS = (1e-3, 1.0)  # um/s, the colour range of every frame (the animation's one scale)


def scenario():
    cfg = SneezeConfig()
    return types.SimpleNamespace(cfg=cfg, protocol=SneezeSchedule(cfg.protocol),
                                 units=Units(1e-3, cfg.material.tissue_modulus, cfg.material.water_density))


def flow(scn, seed: int, swirl: float):
    """Positions over the modelled half of the section, a swirl of water about a point that moves
    with ``seed``, and a body indicator whose outline is a disc of radius 0.4 + 0.1 seed (mm)."""
    geo = scn.cfg.sponge
    rng = np.random.default_rng(0)  # the same positions in every flow, as a run's P1 nodes
    xy = np.column_stack([rng.uniform(0.0, 0.5 * geo.bath_width, 3000), rng.uniform(0.0, geo.bath_height, 3000)])
    xy[:4] = [[0, 0], [0.5 * geo.bath_width, 0], [0, geo.bath_height], [0.5 * geo.bath_width, geo.bath_height]]
    centre = np.array([0.3 + 0.2 * seed, 0.5 * geo.bath_height])
    d = xy - centre
    values = swirl * np.column_stack([-d[:, 1], d[:, 0]]) * np.exp(-np.sum(d ** 2, axis=1))[:, None]
    speed_to_units = scn.units.length / scn.units.time * 1e6  # um/s per velocity unit
    body = (np.hypot(*(xy - [0.0, 1.0]).T) < 0.4 + 0.1 * seed).astype(float)
    return xy, values / speed_to_units, body


def whole_figure(scn, this_flow, t_s: float) -> np.ndarray:
    picture = FlowPicture(scn, this_flow, dpi=72, t_s=t_s, speed_range=SPEEDS, streamlines=False)
    picture.fig.canvas.draw()
    pixels = np.asarray(picture.fig.canvas.buffer_rgba())[..., :3].astype(int)
    picture.close()
    return pixels


def test_a_frame_drawn_over_the_fixed_parts_is_the_whole_figure_of_its_flow():
    """The second frame of one picture (a different flow, time and phase from the first) against
    a whole figure of that flow: at most 0.01 % of the pixels (24 of 246,000) differ by more than
    40 of 255 (none did), while the two flows' figures differ in 27 % of them. Fails if a frame
    does not restore the fixed parts first (the first frame's colours, arrows and outline stay
    under the second's: 0.64 % of the pixels differ, checked), if the fixed lines are not drawn
    over the new colours (the dotted outline at rest hidden: 0.20 %), if the title (0.31 %) or the
    time mark (0.019 %) is not drawn again."""
    scn = scenario()
    first, second = flow(scn, 0, 30.0), flow(scn, 1, 3.0)
    t_first, t_second = 60.0, 400.0
    assert scn.protocol.phase_name(t_first) != scn.protocol.phase_name(t_second)
    picture = FlowPicture(scn, first, dpi=72, t_s=t_first, speed_range=SPEEDS, streamlines=False)
    picture.frame(first, t_first)
    framed = picture.frame(second, t_second).astype(int)
    picture.close()
    whole = whole_figure(scn, second, t_second)
    other = whole_figure(scn, first, t_first)
    assert framed.shape == whole.shape
    differ = np.mean(np.abs(framed - whole).max(axis=2) > 40)
    flows_differ = np.mean(np.abs(other - whole).max(axis=2) > 40)
    assert differ <= 1e-4, f"{differ:.2%} of the frame's pixels differ from the whole figure's"
    assert flows_differ > 2e-2, f"the two flows' figures differ in only {flows_differ:.2%} of the pixels"
