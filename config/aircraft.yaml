# An aircraft's primary and secondary flight-control actuators in one eha node:
#   eha_node --ros-args --params-file config/aircraft.yaml
#   eha_demo --aircraft                 (runs it and drives every surface)
# Node-level physical parameters are the defaults every actuator starts from (see
# config/eha.yaml for all of them, with units); <actuator>.preset picks an actuator's
# preset, and <actuator>.<parameter> (nested below) overrides one value for one actuator.
# SI units: travel in rad, gains in A/rad, friction in N*m, inertia in kg*m^2.
# The values are plausible, not any aircraft's: travel as on a transport aircraft,
# spoilers irreversible (they must hold against the airload when their hydraulics fail),
# and friction differing left to right as a fleet's actuators differ.
eha:
  ros__parameters:
    model: first_order
    rate: 1000.0
    preset: reversible
    actuators: [left_aileron, right_aileron, left_elevator, right_elevator, rudder,
                left_spoiler, right_spoiler]
    # Ailerons: +-25 deg, the reference gains.
    left_aileron:
      travel_limit_rad: 0.4363323129985824        # 25 deg
      static_friction_nm: 1.5
      dynamic_friction_nm: 1.0
    right_aileron:
      travel_limit_rad: 0.4363323129985824
      static_friction_nm: 1.7
      dynamic_friction_nm: 1.1
    # Elevators: +-30 deg, a stiffer loop and more friction (larger seals).
    left_elevator:
      kp_a_per_rad: 0.06
      static_friction_nm: 2.0
      dynamic_friction_nm: 1.4
    right_elevator:
      kp_a_per_rad: 0.06
      static_friction_nm: 2.1
      dynamic_friction_nm: 1.5
    # Rudder: +-30 deg, a heavier surface and a softer loop.
    rudder:
      kp_a_per_rad: 0.04
      inertia_kg_m2: 0.002
      static_friction_nm: 2.5
      dynamic_friction_nm: 1.8
    # Spoilers: +-45 deg, irreversible, fast.
    left_spoiler:
      preset: irreversible
      travel_limit_rad: 0.7853981633974483        # 45 deg
      kp_a_per_rad: 0.08
      static_friction_nm: 1.0
      dynamic_friction_nm: 0.7
    right_spoiler:
      preset: irreversible
      travel_limit_rad: 0.7853981633974483
      kp_a_per_rad: 0.08
      static_friction_nm: 1.1
      dynamic_friction_nm: 0.8
