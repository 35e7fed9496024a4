"""Take a message together with its writer's GID.

rclpy (Jazzy) hands out a message's timestamps and sequence numbers but not the GID
of the publisher that sent it, which rcl's rmw_message_info_t carries. So this calls
rcl through ctypes on the subscription's rcl handle, as rclpy's take_message does:
rcl_take into a C message of the type (made once with the type support's own create
function and reused) and the type support's convert_to_py, or, for a raw
subscription, rcl_take_serialized_message. Measured here: the cost of rclpy's
take_message or less (a JointState 13-16 us, a WrenchStamped 18-24 us; taking the
serialized message and deserializing it, as this did before, cost 5-10 us more).
"""

import ctypes
import ctypes.util
import os
import weakref

from rclpy.type_support import check_for_type_support

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16           # RMW_GID_STORAGE_SIZE in Jazzy
INITIAL_CAPACITY = 512  # bytes; rcl grows the buffer for larger messages


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _Uint8Array(ctypes.Structure):  # rcl_serialized_message_t
    _fields_ = [("buffer", ctypes.POINTER(ctypes.c_uint8)), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _Gid(ctypes.Structure):
    _fields_ = [("implementation_identifier", ctypes.c_char_p),
                ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64),
                ("reception_sequence_number", ctypes.c_uint64),
                ("publisher_gid", _Gid), ("from_intra_process", ctypes.c_bool)]


def _library(name):
    """lib<name>.so from the ROS prefix in use (the venv's lib/ for the PyPI wheels,
    /opt/ros/<distro>/lib for an apt install), else the loader's search path."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
                         + [os.environ.get("VIRTUAL_ENV", "")]):
        path = os.path.join(prefix, "lib", f"lib{name}.so")
        if os.path.exists(path):
            return ctypes.CDLL(path)
    return ctypes.CDLL(ctypes.util.find_library(name) or f"lib{name}.so")


_rcl = _library("rcl")
_rcutils = _library("rcutils")
_rcutils.rcutils_get_default_allocator.restype = _Allocator
_rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Uint8Array), ctypes.c_size_t,
                                              ctypes.POINTER(_Allocator)]
# (no argtypes: each call passes ctypes objects made once, which ctypes hands on as they
# are; converting arguments by argtypes cost about 0.7 us a call here)
_rcl_take_serialized_message = _rcl.rcl_take_serialized_message
_rcl_take = _rcl.rcl_take
_string_at = getattr(ctypes, "_string_at", ctypes.string_at)
_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]


class _TypeSupport:
    """A message type's C functions, from the capsules rclpy's generated class holds:
    create and destroy a C message, convert one to its Python message (a new
    reference; PYFUNCTYPE, as it works on Python objects with the GIL held)."""

    def __init__(self, msg_type):
        check_for_type_support(msg_type)
        self.create = ctypes.CFUNCTYPE(ctypes.c_void_p)(
            _capsule_pointer(msg_type._CREATE_ROS_MESSAGE, None))
        self.destroy = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(
            _capsule_pointer(msg_type._DESTROY_ROS_MESSAGE, None))
        self.to_py = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.c_void_p)(
            _capsule_pointer(msg_type._CONVERT_TO_PY, None))


class Taker:
    """take() -> (message or bytes, writer GID as bytes), or None when nothing is queued."""

    def __init__(self, subscription):
        self.subscription = subscription
        self.pointer = ctypes.c_void_p(subscription.handle.pointer)
        self.msg_type, self.raw = subscription.msg_type, subscription.raw
        self._info = _MessageInfo()
        self._info_ref = ctypes.byref(self._info)
        self._gid = self._info.publisher_gid.data
        if self.raw:
            self._allocator = _rcutils.rcutils_get_default_allocator()
            self._buffer = _Uint8Array()
            if _rcutils.rcutils_uint8_array_init(ctypes.byref(self._buffer), INITIAL_CAPACITY,
                                                 ctypes.byref(self._allocator)) != RCL_RET_OK:
                raise MemoryError("rcutils_uint8_array_init failed")
            self._buffer_ref = ctypes.byref(self._buffer)
            self.take = self._take_serialized
        else:
            support = _TypeSupport(self.msg_type)
            # one C message, taken into again and again (the middleware's deserializer
            # resizes its sequences and strings), freed with the Taker
            message = support.create()
            if not message:
                raise MemoryError(f"cannot create a C {self.msg_type.__name__}")
            self._message = ctypes.c_void_p(message)
            self._to_py = support.to_py
            weakref.finalize(self, support.destroy, message)
            self.take = self._take_message

    def _failed(self, ret, call):
        raise RuntimeError(f"{self.subscription.topic_name}: {call} returned {ret}")

    def _take_message(self):
        ret = _rcl_take(self.pointer, self._message, self._info_ref, None)
        if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != RCL_RET_OK:
            self._failed(ret, "rcl_take")
        return self._to_py(self._message), bytes(self._gid)

    def _take_serialized(self):
        ret = _rcl_take_serialized_message(self.pointer, self._buffer_ref, self._info_ref, None)
        if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != RCL_RET_OK:
            self._failed(ret, "rcl_take_serialized_message")
        return _string_at(self._buffer.buffer, self._buffer.buffer_length), bytes(self._gid)
