"""Wrist force/torque sensing, acceleration observer and contact wrench estimation after
Haddadin et al., "Dribbling with an elastic..." T-RO 2018, Section IV-D (eqs. 66-83, Fig. 21).

Modules::

    force_sensor          -- WristForceTorqueSensor: weld-joint reaction -> sensed wrench, (77)-(78)
    acceleration_observer -- AccelerationObserver: velocity disturbance observer (66), (76), (83)
    wrench_estimator      -- ContactWrenchEstimator: load and gravity compensation (79)-(81), (83)
    joint_torque_wrench   -- JointTorqueWrenchEstimator: tau_ext and the hand wrench from joint
                             torques psi(theta - q) (no wrist sensor; the elastic arm)
    sensor_faults         -- SensorFault: lost packets (last value held), extra latency, bias and
                             noise between a sensor and its reader (the fault campaign)

Conventions shared by all three: every wrench is FORCE FIRST, [f (3); m (3)], as the paper
writes EE_F_ext (77)-(83); every spatial acceleration is in Drake's order, rotational first,
[alpha (3); a (3)]; the sensor frame {S} is the child frame
of the weld joint ``wrist_sensor`` which, for ``urdf/lwr3_7dof.urdf``, is the hand body frame
itself, i.e. {S} = {EE} (identity rotation, zero offset). The code handles a general constant
X_EE_S nevertheless.
"""
from systems.sensing.acceleration_observer import AccelerationObserver, AccelerationObserverParams
from systems.sensing.force_sensor import ForceSensorParams, WristForceTorqueSensor, add_wrist_sensor
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
from systems.sensing.sensor_faults import SensorFault, SensorFaultParams
from systems.sensing.wrench_estimator import ContactWrenchEstimator, HandLoad

__all__ = ["ForceSensorParams", "WristForceTorqueSensor", "add_wrist_sensor", "AccelerationObserver",
           "AccelerationObserverParams", "ContactWrenchEstimator", "HandLoad", "JointTorqueWrenchEstimator",
           "SensorFault", "SensorFaultParams"]
