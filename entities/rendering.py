"""Picks a headless OpenGL backend before dm_control is first imported.

dm_control reads MUJOCO_GL once, on import. Without a display the default
(GLFW) cannot open a context, so default to EGL (Mesa's software renderer on
machines without a GPU). A user's own MUJOCO_GL always wins.

Mesa's software renderer and libraries that bundle their own LLVM.
dm_control's EGL backend initialises an EGL display when it is imported,
and Mesa's EGL then loads its driver (swrast_dri.so, which needs the
system's libLLVM) with RTLD_GLOBAL: from then on every LLVM symbol of that
libLLVM is in the process's global scope. Triton's extension module
(triton/_C/libtriton.so, which torch's optimizers import through
torch._dynamo) links its own, newer LLVM statically but exports its symbols
without -Bsymbolic, so the dynamic linker binds its references to the
global scope first: about 11,700 of them went to the system's libLLVM-15
(LD_DEBUG=bindings), and the first static constructor that ran,
`llvm::cl::Option::addArgument` from BitcodeWriter.cpp, crashed in
`llvm::StringMapImpl::LookupBucketFor` of libLLVM-15 on data laid out for
the other LLVM (gdb backtrace). Importing triton first works only because
its symbols are then bound before the driver's arrive.

The finder below loads such a module with RTLD_DEEPBIND when an LLVM is
already in the global scope, so that the module's references bind to its
own definitions first; with no global LLVM (no Mesa, a GPU's EGL) it
changes nothing. The rest of the process keeps its usual dlopen flags.
"""

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys

if 'MUJOCO_GL' not in os.environ and not os.environ.get('DISPLAY'):
  os.environ['MUJOCO_GL'] = 'egl'
if os.environ.get('MUJOCO_GL') == 'egl':
  os.environ.setdefault('PYOPENGL_PLATFORM', 'egl')

# Extension modules that carry a private copy of LLVM with exported symbols.
MODULES_WITH_BUNDLED_LLVM = frozenset({'triton._C.libtriton'})
# Any LLVM shared library exports its C API; this one exists in all versions.
_LLVM_PROBE_SYMBOL = 'LLVMContextCreate'


def llvm_in_global_scope():
  """Whether a shared LLVM's symbols are visible to every library loaded now."""
  import ctypes  # pylint: disable=import-outside-toplevel
  try:
    ctypes.CDLL(None)[_LLVM_PROBE_SYMBOL]
  except AttributeError:
    return False
  return True


class _DeepBindLoader(importlib.machinery.ExtensionFileLoader):
  """Loads an extension module with RTLD_DEEPBIND added to the dlopen flags."""

  def create_module(self, spec):
    flags = sys.getdlopenflags()
    sys.setdlopenflags(flags | os.RTLD_DEEPBIND)
    try:
      return super().create_module(spec)
    finally:
      sys.setdlopenflags(flags)


class _BundledLlvmFinder(importlib.abc.MetaPathFinder):
  """Finds the modules of MODULES_WITH_BUNDLED_LLVM, to deep-bind them."""

  def find_spec(self, fullname, path, target=None):
    if fullname not in MODULES_WITH_BUNDLED_LLVM:
      return None
    spec = importlib.machinery.PathFinder.find_spec(fullname, path, target)
    if (spec is None
        or not isinstance(spec.loader, importlib.machinery.ExtensionFileLoader)
        or not llvm_in_global_scope()):
      return spec
    return importlib.util.spec_from_file_location(
        fullname, spec.origin, loader=_DeepBindLoader(fullname, spec.origin))


def install_llvm_isolation():
  """Puts the finder first on sys.meta_path, once per process."""
  if hasattr(os, 'RTLD_DEEPBIND') and not any(
      isinstance(finder, _BundledLlvmFinder) for finder in sys.meta_path):
    sys.meta_path.insert(0, _BundledLlvmFinder())


install_llvm_isolation()
