"""The path figures draw every opening, barrier part, obstacle and payload.

A sketch is read from real arenas (the paper's slit, a window, a realistic
scene with distractors), and the drawing is checked on a hand-made arena
with two barriers, three openings, an obstacle and two payloads.
"""

import json

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # pylint: disable=g-import-not-at-top
import numpy as np
import pytest

from morph_tasks import registry
from morph_tasks.apps import arena_sketch
from morph_tasks.apps import figures


def _sketch(name, seed=0, conditions='ideal'):
  env = registry.load(name, seed=seed, conditions=conditions)
  env.reset()
  sketch = arena_sketch.sketch_of(env)
  scene = env.task.arena.scene
  env.close()
  return sketch, scene


def test_the_paper_arena_is_one_slit_between_two_walls():
  sketch, _ = _sketch('paper_box')
  (opening,) = sketch.openings
  assert opening['kind'] == 'slit'
  assert opening['width_m'] == pytest.approx(0.60)
  assert (opening['entrance_x_m'], opening['exit_x_m']) == pytest.approx(
      (3.2, 4.0))
  assert len(sketch.barrier_blocks) == 2
  assert not sketch.obstacles and not sketch.distractors
  for block in sketch.barrier_blocks:
    assert block.x_range_m == pytest.approx((3.2, 4.0))
    ys = [y for _, y in block.outline_xy_m]
    # Each wall reaches from the slit's side to the room's.
    assert max(abs(min(ys)), abs(max(ys))) == pytest.approx(3.0)
    assert min(abs(min(ys)), abs(max(ys))) == pytest.approx(0.30)
  assert sketch.pickups_xy_m == ((2.0, 0.0),)
  assert sketch.drop_xy_m == (5.0, 0.0)


def test_a_window_is_bounded_above_and_below():
  sketch, _ = _sketch('window_box')
  (opening,) = sketch.openings
  assert (opening['bottom_m'], opening['top_m']) == pytest.approx((0.3, 1.85))
  # Two walls, a lintel and a sill.
  assert len(sketch.barrier_blocks) == 4


def test_distractors_are_drawn_as_such_and_hidden_slots_not_at_all():
  for seed in range(4):
    sketch, scene = _sketch('random_any', seed=seed, conditions='realistic')
    assert len(sketch.distractors) == len(scene.distractor_xy_m)
    assert not sketch.obstacles
    for block, xy in zip(sketch.distractors, scene.distractor_xy_m):
      assert np.mean(block.outline_xy_m, axis=0) == pytest.approx(xy,
                                                                 abs=1e-6)


def test_a_sketch_reads_back_from_its_json():
  sketch, _ = _sketch('window_box')
  again = arena_sketch.ArenaSketch.from_dict(
      json.loads(json.dumps(sketch.as_dict())))
  assert again == sketch


def _box(x_range_m, y_range_m, z_range_m):
  (x0, x1), (y0, y1) = x_range_m, y_range_m
  return arena_sketch.Block(((x0, y0), (x1, y0), (x1, y1), (x0, y1)),
                            z_range_m)


def _opening(kind, x_range_m, centre_y_m, width_m, bottom_m, top_m):
  return dict(kind=kind, entrance_x_m=x_range_m[0], exit_x_m=x_range_m[1],
              centre_y_m=centre_y_m, width_m=width_m, bottom_m=bottom_m,
              top_m=top_m)


# Two barriers: a slit and a window side by side in the first, a slit in
# the second; a crate between them; a distractor; two pickup spots.
SLALOM = arena_sketch.ArenaSketch(
    x_range_m=(-1.5, 9.0), half_width_m=3.0, height_m=3.5,
    openings=(_opening('slit', (3.0, 3.5), -1.0, 0.7, 0.0, 3.5),
              _opening('window', (3.0, 3.5), 1.0, 0.8, 0.4, 2.1),
              _opening('slit', (5.5, 6.0), 0.5, 0.7, 0.0, 3.5)),
    barrier_blocks=(_box((3.0, 3.5), (-3.0, -1.35), (0.0, 3.5)),
                    _box((3.0, 3.5), (-0.65, 0.6), (0.0, 3.5)),
                    _box((3.0, 3.5), (1.4, 3.0), (0.0, 3.5)),
                    _box((3.0, 3.5), (0.6, 1.4), (2.1, 3.5)),
                    _box((3.0, 3.5), (0.6, 1.4), (0.0, 0.4)),
                    _box((5.5, 6.0), (-3.0, 0.15), (0.0, 3.5)),
                    _box((5.5, 6.0), (0.85, 3.0), (0.0, 3.5))),
    obstacles=(_box((4.3, 4.7), (-0.2, 0.2), (0.0, 1.0)),),
    distractors=(_box((1.0, 1.2), (1.5, 1.7), (0.0, 0.1)),),
    pickups_xy_m=((2.0, 0.0), (2.2, 1.0)), drop_xy_m=(7.5, 0.0),
    drop_radius_m=0.3)


def _trace(steps=50, payloads=2):
  t = np.linspace(0.0, 40.0, steps)
  x = np.linspace(0.0, 8.0, steps)
  trace = dict(time_s=t, x_m=x, y_m=np.sin(x), z_m=np.full(steps, 1.5),
               reference_x_m=x, reference_y_m=np.sin(x),
               reference_z_m=np.full(steps, 1.5))
  for i in range(payloads):
    # As the runner names them: the first plain, the others numbered.
    stem = 'payload' if i == 0 else f'payload_{i}'
    for axis, values in (('x', x), ('y', np.sin(x)), ('z', np.full(steps,
                                                                    0.8))):
      trace[f'{stem}_{axis}_m'] = values + i
  return trace


def _gids(ax, prefix):
  return sorted(p.get_gid() for p in ax.patches
                if (p.get_gid() or '').startswith(prefix))


@pytest.fixture
def axes():
  fig, axes = plt.subplots(1, 2)
  yield axes
  plt.close(fig)


def test_the_side_view_draws_one_patch_per_opening_from_bottom_to_top(axes):
  figures.draw_xz_path(axes[0], _trace(), SLALOM)
  patches = {p.get_gid(): p for p in axes[0].patches}
  assert _gids(axes[0], 'opening') == ['opening_0', 'opening_1', 'opening_2']
  window = patches['opening_1']
  assert window.get_y() == pytest.approx(0.4)
  assert window.get_height() == pytest.approx(2.1 - 0.4)
  assert window.get_x() == pytest.approx(3.0)
  # The figure reaches above the window's top and the flight.
  assert axes[0].get_ylim()[1] > 2.1
  assert len(_gids(axes[0], 'obstacle')) == 1
  # The vehicle, the reference and both payloads.
  assert {line.get_label() for line in axes[0].lines} >= {
      'vehicle', 'reference', 'payload 0', 'payload 1'}


def test_the_overhead_view_draws_the_arena_from_above(axes):
  ax = axes[1]
  figures.draw_xy_path(ax, _trace(), SLALOM)
  assert _gids(ax, 'opening') == ['opening_0', 'opening_1', 'opening_2']
  assert len(_gids(ax, 'barrier')) == len(SLALOM.barrier_blocks)
  assert len(_gids(ax, 'obstacle')) == 1
  assert len(_gids(ax, 'distractor')) == 1
  patches = {p.get_gid(): p for p in ax.patches}
  assert patches['opening_2'].get_y() == pytest.approx(0.5 - 0.35)
  assert patches['opening_2'].get_width() == pytest.approx(0.5)
  assert patches['drop_zone'].center == pytest.approx((7.5, 0.0))
  assert patches['drop_zone'].radius == pytest.approx(0.3)
  assert ax.get_xlim() == pytest.approx((-1.5, 9.0))
  assert ax.get_ylim() == pytest.approx((-3.0, 3.0))
  assert ax.get_aspect() == 1.0
  pickup = next(line for line in ax.lines if line.get_label() == 'pickup')
  assert np.array(pickup.get_xydata()) == pytest.approx(
      np.array(SLALOM.pickups_xy_m))
  assert {line.get_label() for line in ax.lines} >= {
      'vehicle', 'payload 0', 'payload 1'}
  trace = _trace()
  for label, stem in (('payload 0', 'payload'), ('payload 1', 'payload_1')):
    (line,) = [l for l in ax.lines if l.get_label() == label]
    assert line.get_xdata() == pytest.approx(trace[f'{stem}_x_m'])


def test_a_one_payload_trace_draws_one_payload(axes):
  trace = _trace(payloads=0)
  trace.update(payload_x_m=trace['x_m'], payload_y_m=trace['y_m'],
               payload_z_m=trace['z_m'] - 0.7)
  figures.draw_xy_path(axes[1], trace, SLALOM)
  labels = [line.get_label() for line in axes[1].lines]
  assert labels.count('payload') == 1


def test_the_stage_figure_shows_the_payload_carried_in_the_passage():
  phases = next(phases for phases, label in figures.STAGE_PHASES
                if label == 'grasp transport')
  passage, transport = np.zeros((2, 2, 3)), np.ones((2, 2, 3))
  assert figures.stage_frame({figures.IN_OPENING_FRAME: passage,
                              'transport': transport}, phases) is passage
  # A mission that never reached an opening: the transport's frame.
  assert figures.stage_frame(dict(transport=transport), phases) is transport
  assert figures.stage_frame({}, phases) is None
