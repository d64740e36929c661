"""Picks a headless OpenGL backend before dm_control is first imported.

dm_control reads MUJOCO_GL once, on import. Without a display the default
(GLFW) cannot open a context, so default to EGL (Mesa's software renderer on
machines without a GPU). A user's own MUJOCO_GL always wins.
"""

import os

if 'MUJOCO_GL' not in os.environ and not os.environ.get('DISPLAY'):
  os.environ['MUJOCO_GL'] = 'egl'
if os.environ.get('MUJOCO_GL') == 'egl':
  os.environ.setdefault('PYOPENGL_PLATFORM', 'egl')
