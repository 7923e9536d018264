# The example bogie of the coupling examples (wheelrail_ros/model/bogie.py), what rides
# on one rail: half of a 2.6 t frame with bounce and pitch, two of the paper's wheels
# (550 kg) 2.5 m apart on the quarter vehicle's primary suspension, and the car body's
# load on the frame's centre, chosen so that each static wheel load is 100 kN:
# (1300 + 2 x 550) kg x 9.80665 m/s^2 + 176464.04 N = 200.0 kN. SI units, downward positive.
bogie:
  frame_mass: 1300.0           # kg, the frame's share on this rail
  frame_pitch_inertia: 1100.0  # kg m^2, about the frame's centre
  wheelbase: 2.5               # m, the trailing wheel 2.5 m behind the leading one
  unsprung_mass: 550.0         # kg per wheel (the paper's M_w)
  stiffness: 1.2e+6            # N/m, primary suspension per wheel
  damping: 10.0e+3             # N s/m, primary suspension per wheel
  body_load: 176464.04         # N, the car body on the frame (secondary suspension)
  gravity: 9.80665             # m/s^2
