"""Writing files so that a crash never leaves one half-written."""

import os
import tempfile


def atomic_write(path, write):
  """Calls write(temp_path), then renames: no half-written file is left."""
  directory = os.path.dirname(os.path.abspath(path))
  os.makedirs(directory, exist_ok=True)
  suffix = os.path.splitext(path)[1]
  handle, temp = tempfile.mkstemp(dir=directory, suffix=suffix, prefix='.tmp')
  os.close(handle)
  try:
    write(temp)
    # mkstemp makes the file private; give it the mode a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temp, 0o666 & ~umask)
    os.replace(temp, path)
  except BaseException:
    if os.path.exists(temp):
      os.remove(temp)
    raise


def write_text(path, text):
  """Writes `text` to `path`, atomically."""

  def write(temp):
    with open(temp, 'w') as f:
      f.write(text)

  atomic_write(path, write)
