"""Kernel launches without Taichi's per-call argument analysis.

Each call of a Taichi 1.7 kernel works out from its arguments, in Python, which compiled kernel
they select (every template argument and array type), then checks and sets each argument through
several layers of Python. Measured here for a small serial kernel of three run-time arguments:
30 microseconds a launch through Taichi, 10 through the shortcut (a kernel of a data_oriented
object: 40 against 17); a preset's frame, stepped and drawn, launches about 7 to 25 kernels.

A kernel's first call with a given set of template arguments and array types (their dtypes,
dimensions and element shapes) goes through Taichi's lookup (compiling on its first call, and
counted by fx.runtime), and the compiled kernel is remembered: later calls with the same ones find
it by the arguments' identities and set the run-time arguments straight into the launch context.
The same compiled kernel, the same arguments: the same results, bit for bit (tested against
Taichi's own path, which FX_TAICHI_LAUNCH=1 restores). Each Taichi runtime has its own (ti.reset
makes a new one).

A call the shortcut does not cover goes through Taichi unchanged: keyword arguments, kernels that
return values or print, autodiff, arguments other than template arguments, Python scalars and
C-contiguous NumPy arrays, and template arguments that cannot be referenced weakly.
"""

import weakref

import numpy as np

TEMPLATE, REAL, SIGNED, UNSIGNED, ARRAY = range(5)
LAUNCHES = {"shortcut": 0, "taichi": 0}  # this process's launches each way (what the tests check)
_PLANS = weakref.WeakSet()
_PRIMITIVE = (bool, int, float, str, type(None))
_SCALARS = (int, float, np.integer, np.floating)
_INTEGERS = (int, np.integer)


class _Plan:
    """How to launch one kernel of one Taichi runtime directly: per argument its kind and
    launch-context index (and for an array the number of element dimensions its shape ends with),
    and the compiled kernels found so far by their template arguments' identities and array types."""

    def __init__(self, kernel, internals):
        self.runtime, self.entries, self.kinds = kernel.runtime, {}, []  # ti.reset makes a new runtime
        _PLANS.add(self)
        self.supported = kernel.return_type is None and not kernel.has_print
        slot = 0
        for argument in kernel.arguments:
            kind = _kind(argument.annotation, internals)
            if kind is None:
                self.supported = False
                break
            if kind[0] == TEMPLATE:
                self.kinds.append((TEMPLATE, None, 0))
            else:
                self.kinds.append((kind[0], (slot,), kind[1]))
                slot += 1

    def signature(self, args):
        """The arguments' key (template identities and values, array types and element shapes), or
        None when a call is not for the shortcut."""
        parts = []
        for (kind, _, drop), value in zip(self.kinds, args):
            if kind == TEMPLATE:
                parts.append(_token(value))
            elif kind == ARRAY:
                if type(value) is not np.ndarray or not value.flags.c_contiguous:
                    return None
                parts.append((value.dtype, value.ndim, value.shape[value.ndim - drop :] if drop else ()))
        return tuple(parts)

    def remember(self, key, args, compiled) -> None:
        """Keep the compiled kernel for this key; an entry goes when an object it names dies (so its
        identity is never taken for another's). An object that cannot be referenced weakly is not
        remembered: its calls keep going through Taichi's lookup."""
        objects = [obj for (kind, _, _), value in zip(self.kinds, args) if kind == TEMPLATE for obj in _objects(value)]
        finalizers = []
        try:
            for obj in objects:
                finalizers.append(weakref.finalize(obj, self.entries.pop, key, None))
        except TypeError:
            for finalizer in finalizers:
                finalizer.detach()
            return
        self.entries[key] = compiled

    def launch(self, compiled, args, prog, internals) -> bool:
        """Set the run-time arguments and launch; False (nothing launched) when a value is not of
        its argument's type, for Taichi's own path to report. Taichi's errors are raised as Taichi
        raises them."""
        context = compiled.make_launch_context()
        for (kind, index, drop), value in zip(self.kinds, args):
            if kind == TEMPLATE:
                continue
            if kind == REAL:
                if not isinstance(value, _SCALARS):
                    return False
                context.set_arg_float(index, float(value))
            elif kind == SIGNED or kind == UNSIGNED:
                if not isinstance(value, _INTEGERS):
                    return False
                if kind == SIGNED:
                    context.set_arg_int(index, int(value))
                else:
                    context.set_arg_uint(index, int(value))
            else:
                shape = value.shape[: value.ndim - drop]
                context.set_arg_external_array_with_shape(index, value.ctypes.data, value.nbytes, shape, 0)
        try:
            data = prog.compile_kernel(prog.config(), prog.get_device_caps(), compiled)
            prog.launch_kernel(data, context)
        except Exception as error:
            raise internals.handle_exception_from_cpp(error) from None
        return True


def remembered() -> int:
    """How many compiled kernels the shortcut holds (one per kernel and set of template arguments and
    array types its calls have used, of objects still alive)."""
    return sum(len(plan.entries) for plan in _PLANS)


def _kind(annotation, internals):
    """(kind, element dimensions) of an argument annotation, or None for one the shortcut leaves to Taichi."""
    if isinstance(annotation, internals.template):
        return TEMPLATE, 0
    if id(annotation) in internals.real_type_ids:
        return REAL, 0
    if id(annotation) in internals.integer_type_ids:
        return (SIGNED if internals.is_signed(internals.cook_dtype(annotation)) else UNSIGNED), 0
    if isinstance(annotation, internals.NdarrayType):
        if annotation.layout != internals.AOS:
            return None
        dtype = annotation.dtype
        return ARRAY, (0 if dtype is None or id(dtype) in internals.primitive_type_ids else dtype.ndim)
    return None


def _token(value):
    """A template argument's part of the key: a Python or NumPy value itself (with its type), a
    tuple's items', else the object's identity."""
    if isinstance(value, _PRIMITIVE):
        return (type(value), value)
    if isinstance(value, np.generic):
        return (type(value), value.item())
    if isinstance(value, tuple):
        return (type(value), tuple(_token(item) for item in value))
    return id(value)


def _objects(value):
    """The objects whose identities a template argument's token holds."""
    if isinstance(value, (*_PRIMITIVE, np.generic)):
        return
    if isinstance(value, tuple):
        for item in value:
            yield from _objects(item)
    else:
        yield value


def install(internals) -> None:
    """Route Taichi's Kernel.__call__ through the shortcut (once a process)."""
    kernel_class = internals.Kernel
    original = kernel_class.__call__
    if getattr(original, "fx_shortcut", False):
        return

    def call(self, *args, **kwargs):
        runtime = self.runtime
        plan = None
        if not (kwargs or runtime.fwd_mode_manager or runtime.target_tape or self.autodiff_mode != internals.NONE):
            plan = self.__dict__.get("fx_plan")
            if plan is None or plan.runtime is not runtime:
                plan = self.fx_plan = _Plan(self, internals)
        key = plan.signature(args) if plan is not None and plan.supported and len(args) == len(plan.kinds) else None
        if key is not None:
            compiled = plan.entries.get(key)
            if compiled is None:
                compiled = self.compiled_kernels[self.ensure_compiled(*args)]
                if self.has_print:  # known once compiled: Taichi waits for a printing kernel's output
                    plan.supported = False
                    LAUNCHES["taichi"] += 1
                    return original(self, *args)
                plan.remember(key, args, compiled)
            if plan.launch(compiled, args, runtime.prog, internals):
                LAUNCHES["shortcut"] += 1
                return None
        LAUNCHES["taichi"] += 1
        return original(self, *args, **kwargs)

    call.fx_shortcut = True
    kernel_class.__call__ = call
