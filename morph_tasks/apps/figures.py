"""Figures and tables of missions, kept apart from the simulation.

Each function takes finished `EpisodeResult`s (or their traces), with the
arenas as `arena_sketch.ArenaSketch`es, and writes one file; nothing here
touches the simulator.
"""

import re

import matplotlib

matplotlib.use('Agg')
from matplotlib import patches  # pylint: disable=g-import-not-at-top
import matplotlib.pyplot as plt  # pylint: disable=g-import-not-at-top
import numpy as np

from morph_tasks.apps import files
from morph_tasks.apps import sweep_stats

# Paper, Table II: the numbers to beat, per payload.
PAPER_TABLE_II = {
    'max_x_overshoot_m': {'box': 0.54, 'cylinder': 0.50, 'sphere': 0.56},
    'max_z_overshoot_m': {'box': 0.08, 'cylinder': 0.07, 'sphere': 0.09},
    'rms_position_error_m': {'box': 0.29, 'cylinder': 0.27, 'sphere': 0.31},
    'final_drop_error_m': {'box': 0.14, 'cylinder': 0.16, 'sphere': 0.18},
    'open_arm_radius_m': {'box': 0.65, 'cylinder': 0.70, 'sphere': 0.64},
    'compact_arm_radius_m': {'box': 0.22, 'cylinder': 0.34, 'sphere': 0.32},
    'arm_radius_reduction_pct': {'box': 66.2, 'cylinder': 51.4,
                                 'sphere': 50.0},
    'open_footprint_area_m2': {'box': 0.84, 'cylinder': 0.87, 'sphere': 0.84},
    'min_footprint_area_m2': {'box': 0.09, 'cylinder': 0.09, 'sphere': 0.21},
    'footprint_reduction_pct': {'box': 89.3, 'cylinder': 89.7, 'sphere': 75.0},
    'corridor_width_m': {'box': 0.60, 'cylinder': 0.60, 'sphere': 0.69},
    'mission_time_s': {'box': 45.0, 'cylinder': 45.0, 'sphere': 45.0},
}
TABLE_ROWS = (
    ('success', 'task completion'), ('mission_time_s', 'mission time (s)'),
    ('max_x_overshoot_m', 'max X overshoot (m)'),
    ('max_z_overshoot_m', 'max Z overshoot (m)'),
    ('rms_position_error_m', 'RMS position error (m)'),
    ('final_drop_error_m', 'final drop error (m)'),
    ('open_arm_radius_m', 'open arm radius (m)'),
    ('compact_arm_radius_m', 'compact arm radius (m)'),
    ('arm_radius_reduction_pct', 'arm-radius reduction (%)'),
    ('open_footprint_area_m2', 'open footprint area (m^2)'),
    ('min_footprint_area_m2', 'minimum footprint area (m^2)'),
    ('footprint_reduction_pct', 'footprint reduction (%)'),
    ('corridor_width_m', 'corridor width passed (m)'),
    ('wall_contacts', 'wall contacts'),
    ('min_wall_clearance_m', 'min wall clearance (m)'),
    ('payload_position_error_m', 'payload position estimate error (m)'),
    ('payload_size_error_pct', 'payload size estimate error (%)'),
    ('shape_estimate', 'shape estimate'),
    ('passage_width_error_m', 'passage width estimate error (m)'),
    ('grasp_force_n', 'grasp force at lift-off (N)'),
    ('grasp_force_margin_n', 'grasp force margin (N)'),
)


def _format(value):
  if value is None:
    return '-'
  if isinstance(value, bool):
    return 'yes' if value else 'no'
  if isinstance(value, str):
    return value
  if isinstance(value, int):
    return str(value)
  return f'{value:.2f}' if abs(value) >= 0.01 or value == 0 else f'{value:.3f}'


def results_table_markdown(results_by_shape):
  """Markdown table: ours beside the paper's Table II, per payload."""
  shapes = list(results_by_shape)
  header = '| metric | ' + ' | '.join(
      f'{s} (ours) | {s} (paper)' for s in shapes) + ' |'
  rule = '|---|' + '---|---|' * len(shapes)
  lines = [header, rule]
  for key, label in TABLE_ROWS:
    cells = []
    for shape in shapes:
      ours = results_by_shape[shape].metrics.get(key)
      if key == 'shape_estimate':
        ours = f'{ours} (true: {results_by_shape[shape].metrics["shape_true"]})'
      paper = PAPER_TABLE_II.get(key, {}).get(shape)
      if key == 'success':
        paper = True
      cells += [_format(ours), _format(paper)]
    lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
  return '\n'.join(lines) + '\n'


def _column(trace, key):
  return np.asarray(trace[key], float)


def plot_results_grid(results_by_shape, sketches, path):
  """The paper's results figure, a column per mission.

  Rows: tracking, morphing, footprint, the X-Z path through every opening
  and the overhead X-Y path. `sketches` holds each mission's
  `ArenaSketch`, under the same keys as `results_by_shape`.
  """
  labels = list(results_by_shape)
  fig, axes = plt.subplots(5, len(labels), figsize=(4.2 * len(labels), 15),
                           squeeze=False)
  for column, label in enumerate(labels):
    trace = results_by_shape[label].trace
    t = _column(trace, 'time_s')
    ax = axes[0, column]
    for axis, colour in (('x', 'C0'), ('y', 'C2'), ('z', 'C1')):
      ax.plot(t, _column(trace, f'reference_{axis}_m'), '--', color=colour,
              lw=1, label=f'{axis} ref')
      ax.plot(t, _column(trace, f'{axis}_m'), color=colour, lw=1.2,
              label=f'{axis}')
    ax.set_title(f'{label}: position tracking')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('position (m)')
    ax.legend(fontsize=7, ncol=3)
    ax = axes[1, column]
    ax.plot(t, _column(trace, 'morph_command_rad'), label='theta_m command')
    ax.plot(t, _column(trace, 'morph_state_rad'), label='tendon state')
    ax2 = ax.twinx()
    ax2.plot(t, _column(trace, 'arm_radius_m'), color='C3', label='r_eff')
    ax2.set_ylabel('arm radius (m)', color='C3')
    ax.set_title('morphology adaptation')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('morph (rad)')
    ax.legend(fontsize=7, loc='upper left')
    ax = axes[2, column]
    ax.plot(t, _column(trace, 'footprint_area_m2'), color='C4')
    forces = sum(_column(trace, f'tip_force_{i}_n') for i in range(4))
    ax3 = ax.twinx()
    ax3.plot(t, forces, color='C5', lw=0.8)
    ax3.set_ylabel('sum of tip forces (N)', color='C5')
    ax.set_title('grasp footprint A_g')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('area (m^2)')
    draw_xz_path(axes[3, column], trace, sketches[label])
    draw_xy_path(axes[4, column], trace, sketches[label])
  fig.tight_layout()
  files.atomic_write(path, lambda p: fig.savefig(p, dpi=90))
  plt.close(fig)


# Colours of the path figures' pieces.
BARRIER_COLOUR = (0.15, 0.3, 0.85)
OPENING_COLOUR = (1.0, 0.85, 0.3)
OBSTACLE_COLOUR = (0.8, 0.45, 0.15)
DISTRACTOR_COLOUR = (0.6, 0.6, 0.6)
DROP_COLOUR = (0.1, 0.7, 0.2)
# The X-Z figure reaches this far above the flight and the windows (m):
# the room is taller than any flight.
XZ_TOP_MARGIN_M = 0.8
_PAYLOAD_COLUMN = re.compile(r'^payload(_\d+)?_x_m$')


def _payload_columns(trace):
  """(label, x column, y column, z column) of each payload in the trace.

  The first payload's columns are `payload_x_m`, ..., the k-th's after it
  `payload_<k>_x_m`, ... (as the runner writes them).
  """
  found = []
  for key in trace:
    match = _PAYLOAD_COLUMN.match(key)
    if match:
      index = int(match.group(1)[1:]) if match.group(1) else 0
      found.append((index, key[:-len('_x_m')]))
  found.sort()
  return [('payload' if len(found) == 1 else f'payload {index}',
           f'{stem}_x_m', f'{stem}_y_m', f'{stem}_z_m')
          for index, stem in found]


def _plot_paths(ax, trace, axis):
  """The reference's, the vehicle's and every payload's path in x and
  `axis` ('y' or 'z')."""
  ax.plot(_column(trace, 'reference_x_m'),
          _column(trace, f'reference_{axis}_m'), '--', color='k', lw=1,
          label='reference')
  ax.plot(_column(trace, 'x_m'), _column(trace, f'{axis}_m'), color='C0',
          label='vehicle')
  for i, (label, x, y, z) in enumerate(_payload_columns(trace)):
    ax.plot(_column(trace, x), _column(trace, y if axis == 'y' else z),
            color=f'C{3 + i}', label=label)


def draw_xz_path(ax, trace, sketch):
  """The side view: vehicle, payloads and reference in X-Z, the barriers'
  x-spans shaded, and every opening as a patch from its bottom to its top.

  Each opening's patch carries the gid `opening_<i>`.
  """
  # Up to above the flight and every window's top (a lintel's underside).
  lintels = [o['top_m'] for o in sketch.openings
             if o['top_m'] < sketch.height_m]
  z_top = min(sketch.height_m, max([np.nanmax(_column(trace, 'z_m'))]
                                   + lintels) + XZ_TOP_MARGIN_M)
  for x_lo, x_hi in sorted({b.x_range_m for b in sketch.barrier_blocks}):
    ax.axvspan(x_lo, x_hi, color=BARRIER_COLOUR, alpha=0.35, lw=0)
  for i, o in enumerate(sketch.openings):
    ax.add_patch(patches.Rectangle(
        (o['entrance_x_m'], o['bottom_m']), o['exit_x_m'] - o['entrance_x_m'],
        min(o['top_m'], z_top) - o['bottom_m'], facecolor=OPENING_COLOUR,
        edgecolor='k', lw=0.8, alpha=0.6, gid=f'opening_{i}',
        label='opening' if i == 0 else None))
  for block in sketch.obstacles:
    x_lo, x_hi = block.x_range_m
    ax.add_patch(patches.Rectangle(
        (x_lo, block.z_range_m[0]), x_hi - x_lo,
        block.z_range_m[1] - block.z_range_m[0], color=OBSTACLE_COLOUR,
        alpha=0.5, gid='obstacle'))
  _plot_paths(ax, trace, 'z')
  ax.set_xlim(*sketch.x_range_m)
  ax.set_ylim(0.0, z_top)
  ax.set_title(f'X-Z path ({len(sketch.openings)} opening'
               f'{"s" if len(sketch.openings) != 1 else ""})')
  ax.set_xlabel('x (m)')
  ax.set_ylabel('z (m)')
  ax.legend(fontsize=7, loc='upper left')


def draw_xy_path(ax, trace, sketch):
  """The overhead view: barriers, openings, obstacles, distractors, the
  pickup spots and the drop zone, with the vehicle's and payloads' paths.

  Gids: `barrier`, `opening_<i>`, `obstacle`, `distractor`, `drop_zone`.
  """
  for block in sketch.barrier_blocks:
    ax.add_patch(patches.Polygon(block.outline_xy_m, color=BARRIER_COLOUR,
                                 alpha=0.8, gid='barrier'))
  for i, o in enumerate(sketch.openings):
    ax.add_patch(patches.Rectangle(
        (o['entrance_x_m'], o['centre_y_m'] - o['width_m'] / 2),
        o['exit_x_m'] - o['entrance_x_m'], o['width_m'],
        facecolor=OPENING_COLOUR, edgecolor='k', lw=0.6, alpha=0.6,
        gid=f'opening_{i}'))
  for gid, blocks, colour in (('obstacle', sketch.obstacles, OBSTACLE_COLOUR),
                              ('distractor', sketch.distractors,
                               DISTRACTOR_COLOUR)):
    for block in blocks:
      ax.add_patch(patches.Polygon(block.outline_xy_m, color=colour,
                                   alpha=0.8, gid=gid))
  ax.add_patch(patches.Circle(sketch.drop_xy_m, sketch.drop_radius_m,
                              color=DROP_COLOUR, alpha=0.4, gid='drop_zone',
                              label='drop zone'))
  pickups = np.asarray(sketch.pickups_xy_m, float)
  ax.plot(pickups[:, 0], pickups[:, 1], 'x', color='k', ms=7,
          label='pickup')
  _plot_paths(ax, trace, 'y')
  ax.set_xlim(*sketch.x_range_m)
  ax.set_ylim(-sketch.half_width_m, sketch.half_width_m)
  ax.set_aspect('equal')
  ax.set_title('overhead X-Y path')
  ax.set_xlabel('x (m)')
  ax.set_ylabel('y (m)')
  ax.legend(fontsize=6, loc='best')


# The stage figure's columns: the frames that may stand for each (the
# first there is; a frame is named for the agent's phase it was taken in,
# or `IN_OPENING_FRAME`), and the paper's name for it. The payload carried
# is shown in the middle of the first opening, where the video's view cuts
# the barriers away.
IN_OPENING_FRAME = 'in_opening'
STAGE_PHASES = ((('approach',), 'approach'), (('alignment',), 'alignment'),
                ((IN_OPENING_FRAME, 'transport'), 'grasp transport'),
                (('exit',), 'release / exit'))


def stage_frame(frames, phases):
  """The frame of the first of `phases` that `frames` holds, or None."""
  return next((frames[phase] for phase in phases if phase in frames), None)


def plot_stage_grid(results_by_shape, path):
  """The paper's stage figure: approach, alignment, transport, release/exit."""
  shapes = list(results_by_shape)
  fig, axes = plt.subplots(len(shapes), len(STAGE_PHASES),
                           figsize=(3.6 * len(STAGE_PHASES), 2.9 * len(shapes)),
                           squeeze=False)
  for row, shape in enumerate(shapes):
    frames = results_by_shape[shape].frames
    for column, (phases, label) in enumerate(STAGE_PHASES):
      ax = axes[row, column]
      ax.axis('off')
      frame = stage_frame(frames, phases)
      if frame is not None:
        ax.imshow(frame)
      ax.set_title(f'{shape}: {label}', fontsize=9)
  fig.tight_layout()
  files.atomic_write(path, lambda p: fig.savefig(p, dpi=90))
  plt.close(fig)


def plot_success_vs(factor, bins, path):
  """A sweep's binned success rate against one factor, 95 % Wilson bars."""
  used = [b for b in bins if b['trials']]
  centres = [(b['low'] + b['high']) / 2 for b in used]
  rates = [b['rate'] for b in used]
  errors = [[max(0.0, b['rate'] - b['ci95_low']) for b in used],
            [max(0.0, b['ci95_high'] - b['rate']) for b in used]]
  fig, ax = plt.subplots(figsize=(5.5, 3.8))
  widths = [b['high'] - b['low'] for b in used]
  if any(widths):
    ax.bar(centres, rates, width=[0.9 * w for w in widths], color='C0',
           alpha=0.35)
  ax.errorbar(centres, rates, yerr=errors, fmt='o', color='C0', capsize=4)
  for x, b in zip(centres, used):
    ax.annotate(f'n={b["trials"]}', (x, 1.06), ha='center', fontsize=7)
  ax.set_ylim(-0.05, 1.15)
  ax.set_xlabel(sweep_stats.FACTORS[factor])
  ax.set_ylabel('success rate (95 % Wilson)')
  ax.set_title(f'success against {factor.replace("_", " ")} '
               f'({sum(b["trials"] for b in used)} trials)')
  fig.tight_layout()
  files.atomic_write(path, lambda p: fig.savefig(p, dpi=90))
  plt.close(fig)
