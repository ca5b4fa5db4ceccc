"""The JSBSim aircraft flying on the actuators' positions (``Aircraft``).

At start-up the aircraft's folder is copied from the jsbsim wheel into a scratch
aircraft root, and its definition rewritten (ElementTree): a property of ours,
``eha/fcs-channels-on``, becomes the first child of ``<flight_control>``, and each gated
channel (the pitch, roll, yaw and spoiler channels of the 737) executes only while it is
1 (JSBSim's channel attribute ``execute``). The aircraft trims with the channels on,
then they are switched off: the stock channels would rewrite the surface properties
every step (the systems run before the aerodynamics inside ``run()``). Before every
``run()`` each surface property is written as its trimmed value plus the linear
combination of the actuators' surface deflections (``config.SurfaceMap``); the
aircraft's own mixing that the aerodynamics reads stays as it is.

The state (``STATE_FIELDS``, one float64 array) is in ROS's frames (``frames``).
jsbsim is imported here only: the actuator node never needs it.
"""

import contextlib
import ctypes
import math
import os
import shutil
import sys
import tempfile
from typing import Optional, Sequence
import xml.etree.ElementTree as ElementTree

import numba
import numpy as np

from .config import FlightConfig, FlightConfigError
from .frames import frd_to_flu, orientation_enu_flu

__all__ = ['Aircraft', 'import_jsbsim', 'JsbsimMissing', 'STATE_FIELDS', 'STATE_INDEX']

# The aircraft state, in this order; SI units, ROS frames (docs/flight.md, "Frames").
STATE_FIELDS = (
    'time_s',
    'qx', 'qy', 'qz', 'qw',             # orientation of base_link (FLU) in ENU
    'p_flu', 'q_flu', 'r_flu',          # body rates [rad/s], FLU
    'ax_flu', 'ay_flu', 'az_flu',       # specific force at the eye point [m/s^2], FLU
    'east_m', 'north_m', 'up_m',        # position from the start [m], ENU
    'u_flu', 'v_flu', 'w_flu',          # velocity [m/s], FLU body axes
    'airspeed_mps', 'altitude_m', 'alpha_rad', 'beta_rad', 'qbar_pa', 'mach',
    'phi_rad', 'theta_rad', 'psi_rad',  # JSBSim's own Euler angles (NED/FRD), for plots
)
STATE_INDEX = {name: i for i, name in enumerate(STATE_FIELDS)}

CHANNELS_ON = 'eha/fcs-channels-on'
FT = 0.3048
PSF = 47.88025898033584
EARTH_RADIUS_M = 6378137.0
# What ``_read_state`` reads, in its order.
_STATE_PROPERTIES = (
    'simulation/sim-time-sec', 'attitude/phi-rad', 'attitude/theta-rad', 'attitude/psi-rad',
    'position/lat-geod-rad', 'position/long-gc-rad', 'position/h-sl-meters',
    'velocities/p-rad_sec', 'velocities/q-rad_sec', 'velocities/r-rad_sec',
    'accelerations/a-pilot-x-ft_sec2', 'accelerations/a-pilot-y-ft_sec2',
    'accelerations/a-pilot-z-ft_sec2', 'velocities/u-fps', 'velocities/v-fps',
    'velocities/w-fps', 'velocities/vt-fps', 'aero/alpha-rad', 'aero/beta-rad',
    'aero/qbar-psf', 'velocities/mach')
_INITIAL = {'altitude_ft': 'ic/h-sl-ft', 'airspeed_kt': 'ic/vc-kts', 'mach': 'ic/mach',
            'heading_deg': 'ic/psi-true-deg', 'gamma_deg': 'ic/gamma-deg',
            'latitude_deg': 'ic/lat-geod-deg', 'longitude_deg': 'ic/long-gc-deg'}


@numba.njit(cache=True)
def _affine(offsets, matrix, x):
    """Return offsets + matrix @ x (compiled: a few actuators cost no array calls)."""
    out = np.empty(offsets.shape[0])
    for j in range(offsets.shape[0]):
        total = 0.0
        for i in range(x.shape[0]):
            total += matrix[j, i] * x[i]
        out[j] = offsets[j] + total
    return out


@numba.njit(cache=True)
def _hinge_loads(qbar, incidences, source, coefficients, angles):
    """Return qbar*(k0 + k_alpha*incidences[source] + k_theta*angles) per actuator.

    ``coefficients`` (3, actuators): each actuator's ``HingeModel.load_coefficients``,
    k_alpha signed by its incidence's sign.
    """
    out = np.empty(angles.shape[0])
    for i in range(angles.shape[0]):
        out[i] = qbar * (coefficients[0, i] + coefficients[1, i] * incidences[source[i]]
                         + coefficients[2, i] * angles[i])
    return out


@contextlib.contextmanager
def _quiet_stdout():
    """Keep JSBSim's own messages (banner, trim reports) off the standard output.

    The programs print their own one-line errors; the aircraft's chatter would add lines.
    JSBSim's Python module writes its C++ output to ``sys.stdout`` (where a console shows
    it) or, where that is not a Python stream, to file descriptor 1: both are diverted.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, 'w') as null:
        os.dup2(null.fileno(), 1)
        try:
            with contextlib.redirect_stdout(null):
                yield
        finally:
            # C++ cout writes through C's stdio buffer: flush it while it goes to null.
            ctypes.CDLL(None).fflush(None)
            os.dup2(saved, 1)
            os.close(saved)


class JsbsimMissing(RuntimeError):
    """The jsbsim wheel is not installed (the flight tools need it)."""


def import_jsbsim():
    """Return the jsbsim module, or raise ``JsbsimMissing`` with how to install it."""
    try:
        import jsbsim
    except ImportError:
        raise JsbsimMissing("the flight tools need JSBSim: pip install 'jsbsim==1.3.*' "
                            "(or pip install 'eha_ros[flight]')") from None
    return jsbsim


class Aircraft:
    """One JSBSim aircraft of ``config``, trimmed, its surfaces ours.

    ``step(angles)`` writes the surfaces from the actuator angles [rad] (in
    ``config.actuator_names`` order) and advances one ``dt`` (1/``rate``, or ``dt`` given).
    ``state`` is the state after the last step (``STATE_FIELDS``), a new array each step.

    :raises FlightConfigError: unknown aircraft, initial conditions or property, a gated
        channel the aircraft lacks, or a trim that fails.
    :raises JsbsimMissing: jsbsim is not installed.
    """

    def __init__(self, config: FlightConfig, dt: Optional[float] = None) -> None:
        """Copy, rewrite, load, initialise and trim the aircraft; switch its channels off."""
        jsbsim = import_jsbsim()
        self.config = config
        self.dt = config.dt if dt is None else dt
        self._scratch = tempfile.mkdtemp(prefix='eha_flight_')
        try:
            with _quiet_stdout():
                self._load(jsbsim)
        except BaseException:
            self.close()
            raise

    def _load(self, jsbsim):
        config = self.config
        source = jsbsim.get_default_root_dir()
        folder = os.path.join(source, 'aircraft', config.aircraft)
        definition = os.path.join(folder, config.aircraft + '.xml')
        if not os.path.isfile(definition):
            known = sorted(name for name in os.listdir(os.path.join(source, 'aircraft'))
                           if os.path.isfile(os.path.join(source, 'aircraft', name,
                                                          name + '.xml')))
            raise FlightConfigError(f'{config.path}: aircraft: {config.aircraft!r} is not a '
                                    f"JSBSim aircraft of the wheel ({', '.join(known)})")
        os.makedirs(os.path.join(self._scratch, 'aircraft'))
        target = os.path.join(self._scratch, 'aircraft', config.aircraft)
        shutil.copytree(folder, target)
        for shared in ('engine', 'systems'):
            os.symlink(os.path.join(source, shared), os.path.join(self._scratch, shared))
        self._gate(os.path.join(target, config.aircraft + '.xml'))
        jsbsim.FGJSBBase().debug_lvl = 0
        fdm = jsbsim.FGFDMExec(self._scratch)
        fdm.set_debug_level(0)
        fdm.set_dt(self.dt)
        if not fdm.load_model(config.aircraft):
            raise FlightConfigError(f'{config.path}: aircraft {config.aircraft!r} did not load')
        self.fdm = fdm
        manager = fdm.get_property_manager()
        for name in [s.prop for s in config.surfaces] + [
                h.incidence.prop for h in config.hinge.values()]:
            if not manager.hasNode(name):
                raise FlightConfigError(f'{config.path}: {name!r} is not a JSBSim property '
                                        f'of the {config.aircraft}')
        self._initialise()
        self.trimmed = {s.prop: fdm[s.prop] for s in config.surfaces}
        fdm[CHANNELS_ON] = 0.0
        index = {name: i for i, name in enumerate(config.actuator_names)}
        ratios = np.array([config.hinge[name].ratio for name in config.actuator_names])
        # Surface property j = trimmed j + sum_i mix[j, i] * theta_i.
        self._mix = np.zeros((len(config.surfaces), len(index)))
        for j, surface in enumerate(config.surfaces):
            for name, weight in surface.weights:
                self._mix[j, index[name]] += weight * ratios[index[name]]
        self._offsets = np.array([self.trimmed[s.prop] for s in config.surfaces])
        self._setters = [manager.get_node(s.prop).set_double_value for s in config.surfaces]
        hinges = [config.hinge[name] for name in config.actuator_names]
        self._qbar = manager.get_node('aero/qbar-psf').get_double_value
        # The incidence properties, each read once a step; per actuator its hinge model's
        # coefficients (k_alpha signed by its incidence's sign) and which incidence.
        incidences = sorted({h.incidence.prop for h in hinges})
        self._incidence_getters = [manager.get_node(prop).get_double_value
                                   for prop in incidences]
        self._incidences = np.empty(len(incidences))
        self._incidence_of = np.array([incidences.index(h.incidence.prop) for h in hinges],
                                      dtype=np.int64)
        coefficients = []
        for h in hinges:
            k0, k_alpha, k_theta = h.load_coefficients()
            coefficients.append((k0, k_alpha * h.incidence.sign, k_theta))
        self._coefficients = np.ascontiguousarray(np.array(coefficients).T)
        self._readers = [manager.get_node(prop).get_double_value for prop in _STATE_PROPERTIES]
        self._run = fdm.run
        self._origin = (fdm['position/lat-geod-rad'], fdm['position/long-gc-rad'],
                        fdm['position/h-sl-meters'])
        self.write_surfaces(np.zeros(len(index)))
        self.loads(np.zeros(len(index)))  # its compiled part loaded here, not in flight
        self.state = self._read_state()

    def _gate(self, path):
        config = self.config
        tree = ElementTree.parse(path)
        control = tree.getroot().find('flight_control')
        if control is None:
            raise FlightConfigError(f'{config.path}: the {config.aircraft} has no '
                                    '<flight_control> to gate')
        # The aircraft's sockets (<input port=...>, <output type=SOCKET>) would be opened by
        # every instance, and a second one could not bind them: the loop needs none.
        for element in tree.getroot().findall('input') + tree.getroot().findall('output'):
            tree.getroot().remove(element)
        switch = ElementTree.Element('property', {'value': '1'})
        switch.text = CHANNELS_ON
        control.insert(0, switch)
        channels = {channel.get('name'): channel for channel in control.findall('channel')}
        for name in config.gated_channels:
            if name not in channels:
                raise FlightConfigError(
                    f'{config.path}: gated_channels: the {config.aircraft} has no FCS channel '
                    f"{name!r} ({', '.join(channels)})")
            channels[name].set('execute', CHANNELS_ON)
        tree.write(path)

    def _initialise(self):
        config, fdm = self.config, self.fdm
        if isinstance(config.initial_conditions, str):
            name = config.initial_conditions
            folder = os.path.join(self._scratch, 'aircraft', config.aircraft)
            if not os.path.isfile(os.path.join(folder, name + '.xml')) or \
                    not fdm.load_ic(name, True):
                raise FlightConfigError(f'{config.path}: initial_conditions: {name!r} is not '
                                        f'an initialisation file of the {config.aircraft}')
        else:
            for key, value in config.initial_values.items():
                fdm[_INITIAL[key]] = value
        fdm['propulsion/set-running'] = -1
        fdm.run_ic()
        try:
            fdm.do_trim(config.trim)
        except Exception as error:  # jsbsim.TrimFailureError, RuntimeError
            raise FlightConfigError(f'{config.path}: the {config.aircraft} does not trim at '
                                    f'these initial conditions (mode {config.trim}): '
                                    f'{error}') from None
        if not all(math.isfinite(fdm[p]) for p in ('attitude/theta-rad', 'aero/qbar-psf')):
            raise FlightConfigError(f'{config.path}: the trim gave a non-finite state')

    def surfaces(self, angles: Sequence[float]) -> np.ndarray:
        """Return each surface property's value for actuator angles ``angles`` [rad]."""
        return _affine(self._offsets, self._mix, np.ascontiguousarray(angles, dtype=float))

    def write_surfaces(self, angles: Sequence[float]) -> None:
        """Write every surface property from actuator angles ``angles`` [rad]."""
        for setter, value in zip(self._setters, self.surfaces(angles).tolist()):
            setter(value)

    def step(self, angles: Sequence[float]) -> None:
        """Write the surfaces from ``angles`` [rad] and advance one step.

        ``state`` is not read here (``read_state``): the loop reads it when it needs it.
        """
        self.write_surfaces(angles)
        if not self._run():
            raise RuntimeError('JSBSim stopped the run')

    def loads(self, angles: np.ndarray) -> np.ndarray:
        """Return each actuator's hinge load TLD [N*m] at ``angles`` [rad] now.

        The hinge model of each surface (``config.HingeModel``) at the present qbar and
        incidence of the aircraft, delta = ratio*angle.
        """
        incidences = self._incidences
        for j, getter in enumerate(self._incidence_getters):
            incidences[j] = getter()
        return _hinge_loads(self._qbar() * PSF, incidences, self._incidence_of,
                            self._coefficients, np.ascontiguousarray(angles, dtype=float))

    def read_state(self) -> np.ndarray:
        """Read the present state (``STATE_FIELDS``) into ``state``; return it (new array)."""
        self.state = self._read_state()
        return self.state

    def _read_state(self) -> np.ndarray:
        (time_s, phi, theta, psi, lat, lon, height, p, q, r, ax, ay, az, u, v, w, vt, alpha,
         beta, qbar, mach) = [read() for read in self._readers]
        lat0, lon0, height0 = self._origin
        values = (
            time_s, *orientation_enu_flu(phi, theta, psi),
            *frd_to_flu((p, q, r)), *frd_to_flu((ax * FT, ay * FT, az * FT)),
            (lon - lon0) * EARTH_RADIUS_M * math.cos(lat0), (lat - lat0) * EARTH_RADIUS_M,
            height - height0,
            *frd_to_flu((u * FT, v * FT, w * FT)),
            vt * FT, height, alpha, beta, qbar * PSF, mach,
            phi, theta, psi)
        return np.array(values, dtype=float)

    def close(self) -> None:
        """Remove the scratch aircraft root."""
        shutil.rmtree(self._scratch, ignore_errors=True)

    def __enter__(self) -> 'Aircraft':
        """Return self."""
        return self

    def __exit__(self, *exc) -> None:
        """Close."""
        self.close()
