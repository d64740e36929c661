"""Every module of the project imports in one process, and the library
stands apart from the apps and the agent.

Each check runs in a fresh interpreter, so what another test imported
first cannot hide a clash (absl flags defined twice) or a dependency.
"""

import os
import pkgutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ('entities', 'arenas', 'morph_tasks', 'agents')
LIBRARY = ('morph_tasks', 'morph_tasks.environment', 'morph_tasks.metrics',
           'morph_tasks.registry', 'morph_tasks.runner',
           'morph_tasks.transport')


def project_modules():
  """Every module of the project's packages, sub-packages included."""
  names = []
  for package in PACKAGES:
    names.append(package)
    for info in pkgutil.walk_packages([os.path.join(ROOT, package)],
                                      prefix=f'{package}.'):
      names.append(info.name)
  return names


def _python(code):
  return subprocess.run([sys.executable, '-c', code], capture_output=True,
                        text=True, timeout=300, check=False, cwd=ROOT,
                        env=dict(os.environ, PYTHONPATH=ROOT))


def test_the_walk_finds_the_apps():
  names = project_modules()
  for app in ('morph_tasks.apps.run', 'morph_tasks.apps.sweep',
              'morph_tasks.apps.bench', 'agents.scripted'):
    assert app in names


def test_every_module_imports_in_one_process():
  modules = project_modules()
  code = ('import importlib\n'
          f'for name in {modules!r}:\n'
          '  importlib.import_module(name)\n'
          'import morph_tasks.apps.run, morph_tasks.apps.sweep, '
          'morph_tasks.apps.bench\n'
          'print("imported", len(' + repr(modules) + '))\n')
  done = _python(code)
  assert done.returncode == 0, done.stderr[-3000:]
  assert f'imported {len(modules)}' in done.stdout


def test_the_apps_define_their_flags_only_when_they_start():
  done = _python('import morph_tasks.apps.run, morph_tasks.apps.sweep, '
                 'morph_tasks.apps.bench\n'
                 'from absl import flags\n'
                 'print(sorted(set(flags.FLAGS) & {"task", "seed", "trials", '
                 '"output", "output_dir"}))\n')
  assert done.returncode == 0, done.stderr[-3000:]
  assert done.stdout.strip() == '[]'


def test_the_library_imports_neither_the_apps_nor_the_agent():
  done = _python('import sys\n'
                 f'for name in {LIBRARY!r}:\n'
                 '  __import__(name)\n'
                 'import morph_tasks\n'
                 'env = morph_tasks.load("paper_box", seed=0)\n'
                 'env.reset()\n'
                 'print(sorted(m for m in sys.modules if m == "agents" or '
                 'm.startswith(("agents.", "morph_tasks.apps"))))\n')
  assert done.returncode == 0, done.stderr[-3000:]
  assert done.stdout.strip().splitlines()[-1] == '[]'
