# eha_ros emulator defaults, ROS 2 params-file layout:
#   eha_node --ros-args --params-file config/eha.yaml
# Every value equals the built-in default (test/test_config.py proves it). SI units; the
# paper symbol (Dalla Vedova et al.) and unit follow each physical parameter.
eha:
  ros__parameters:
    model: first_order        # first_order (degraded, J neglected) | second_order (reference)
    preset: reversible        # reversible | irreversible: sets EtOJ and EtAJ
    rate: 1000.0              # model steps per second [Hz]; read-only at runtime
    publish_divider: 1        # publish every Nth model step
    joint_name: eha           # JointState name
    record: true              # record each run to a bag directory (eha_replay re-runs it)
    record_dir: eha_runs      # run files go here, relative to the working directory
    # Physical parameters: changeable at runtime, validated, applied between two steps.
    # opposing_efficiency (EtOJ) and aiding_efficiency (EtAJ) come from the preset;
    # give them here only to override it.
    kp_a_per_rad: 0.05                            # Kp [A/rad]
    ki_a_per_rad_s: 0.02                          # Ki [A/(rad*s)]
    kd_a_s_per_rad: 0.0                           # Kd [A*s/rad]
    current_max_a: 0.01                           # CorM [A]
    torque_motor_gain_nm_per_a: 3.0               # GM [N*m/A]
    flapper_stiffness_nm_per_m: 1000.0            # KF [N*m/m]
    feedback_stiffness_nm_per_m: 60.0             # KFB [N*m/m]
    flapper_max_m: 3.0e-05                        # XFM [m]
    spool_rate_gain_per_s: 4167.0                 # GXF [1/s]
    spool_max_m: 5.0e-04                          # XSM [m]
    pressure_gain_pa_per_m: 1.38e+11              # GP [Pa/m]
    flow_gain_m2_per_s: 0.02                      # GQ [m^3/s/m]
    supply_pressure_pa: 2.07e+07                  # PSR [Pa]
    displacement_m3_per_rad: 2.0e-06              # Disp [m^3/rad]
    motor_damping_nm_s_per_rad: 0.1               # CM [N*m*s/rad]
    inertia_kg_m2: 0.001                          # J [kg*m^2]
    static_friction_nm: 1.5                       # TFRs0 [N*m]
    dynamic_friction_nm: 1.0                      # TFRd0 [N*m]
    travel_limit_rad: 0.5235987755982988          # THM [rad]
