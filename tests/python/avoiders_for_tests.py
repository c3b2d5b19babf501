"""Python avoiders for the package's tests: one that keeps the contract and three with an
ordinary bug each. Importable by name, so that the contract check's fresh process can make them."""

import weakref

import numpy as np

import saa

_instances = weakref.WeakSet()


@saa.register_avoider
class Sidestep:
    """Steps away from the nearest threat at r_max."""

    name = "py_sidestep"

    def __new__(cls):
        obj = super().__new__(cls)
        _instances.add(obj)
        return obj

    @staticmethod
    def live():
        """Instances of this class and its subclasses not yet released."""
        return len(_instances)

    def reset(self):
        pass

    def command(self, inp):
        t = inp.threats
        if len(t) == 0:
            return inp.pilot_velocity_mps
        away = inp.uav_position_m - t.position_m[int(np.argmin(t.rd_m))]
        n = np.linalg.norm(away)
        return away / n * inp.r_max_mps if n > 0 else np.zeros(2)


@saa.register_avoider
class Overspeed(Sidestep):
    """Steps away at twice r_max: not bounded."""

    name = "py_overspeed"

    def command(self, inp):
        return 2.0 * np.asarray(super().command(inp)) if len(inp.threats) else inp.pilot_velocity_mps


@saa.register_avoider
class Latch(Sidestep):
    """Latches a side after 80 calls, and reset() forgets to clear the latch."""

    name = "py_latch"

    def __init__(self):
        self.calls = 0

    def reset(self):
        pass

    def command(self, inp):
        self.calls += 1
        v = np.asarray(super().command(inp), dtype=float)
        return -v if self.calls > 80 else v


@saa.register_avoider
class Raises(Sidestep):
    """Divides by the number of threats but one, which is zero with one threat."""

    name = "py_raises"

    def command(self, inp):
        if len(inp.threats) == 0:
            return inp.pilot_velocity_mps
        return np.asarray(super().command(inp)) * (1.0 / (len(inp.threats) - 1))
