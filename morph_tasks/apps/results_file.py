"""A sweep's results: a JSON Lines file written exactly once per trial.

Rows are appended and fsync'd one at a time by one process holding an
exclusive lock, so a sweep killed at any instant (SIGKILL included) leaves
every finished row and at most one torn last line, which the next open
drops before the sweep resumes.
"""

import fcntl
import json
import os

from absl import logging

from morph_tasks.apps import files
from morph_tasks.apps import sweep_trials


def read_rows(path):
  """Rows of a results file: (rows, bad line numbers, torn tail bytes).

  A last line without its newline is a torn write, unless it parses (then
  it is a good row whose newline is missing). Duplicates keep the first.
  """
  with open(path, 'rb') as f:
    data = f.read()
  end = data.rfind(b'\n') + 1
  lines, tail = data[:end].split(b'\n')[:-1], data[end:]
  rows, bad, seen, torn = [], [], set(), b''
  for number, line in enumerate(lines + [tail], 1):
    if not line.strip():
      continue
    row = _parse_row(line)
    if row is None:
      if number <= len(lines):
        bad.append(number)
      else:
        torn = tail
    elif sweep_trials.row_key(row) not in seen:
      seen.add(sweep_trials.row_key(row))
      rows.append(row)
  return rows, bad, torn


def _parse_row(line):
  try:
    row = json.loads(line)
    sweep_trials.row_key(row)
  except (ValueError, KeyError, TypeError):
    return None
  return row if isinstance(row.get('metrics'), dict) else None


class ResultsFile:
  """The sweep's JSON Lines file: locked, repaired, appended and fsync'd."""

  def __init__(self, path):
    self.path = path
    self._fd = None
    self._created = False
    self.appended = 0

  def open(self):
    """Opens (creating) and locks the file, repairing a torn tail: rows."""
    directory = os.path.dirname(os.path.abspath(self.path))
    os.makedirs(directory, exist_ok=True)
    self._created = not os.path.exists(self.path)
    self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
    try:
      fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
      self.close()
      raise ValueError(
          f'{self.path} is being written by another sweep') from None
    rows, bad, torn = read_rows(self.path)
    size = os.fstat(self._fd).st_size
    if bad:
      logging.warning('%s: dropping %d unreadable line(s): %s', self.path,
                      len(bad), bad)
      self._rewrite(rows)
    elif torn:
      logging.warning('%s: dropping a torn last line (%d bytes) left by an '
                      'interrupted sweep', self.path, len(torn))
      os.ftruncate(self._fd, size - len(torn))
      os.fsync(self._fd)
    elif size and _last_byte(self._fd, size) != b'\n':
      self._write(b'\n')  # A good last row without its newline.
    return rows

  def _rewrite(self, rows):
    files.atomic_write(self.path, lambda p: _write_lines(p, rows))
    os.close(self._fd)  # The old file's, now replaced.
    self._fd = os.open(self.path, os.O_RDWR | os.O_APPEND)
    fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

  def append(self, row):
    self._write((json.dumps(row) + '\n').encode())
    self.appended += 1

  def _write(self, data):
    view = memoryview(data)
    while view:
      view = view[os.write(self._fd, view):]
    os.fsync(self._fd)

  def close(self):
    """Closes and unlocks; removes the file if this sweep made it in vain."""
    if self._fd is not None:
      if self._created and not self.appended:
        os.remove(self.path)
      os.close(self._fd)  # Also releases the lock.
      self._fd = None


def _last_byte(fd, size):
  return os.pread(fd, 1, size - 1)


def _write_lines(path, rows):
  with open(path, 'w') as f:
    for row in rows:
      f.write(json.dumps(row) + '\n')
    f.flush()
    os.fsync(f.fileno())
