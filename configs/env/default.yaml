# Every env option with its default (SI units: m, s, rad). Pass to the env as
#   gymnasium.make("OccGrid-v0", config="configs/env/default.yaml")
# and override any key as a keyword: gymnasium.make(..., sonar={"noise_std": 0.0}).
# Unknown keys and impossible values raise occgrid_env.ConfigError naming the key.
world:
  name: maze               # open | maze | office | tiny | random | path/to/ros_map.yaml
  start_pose: null         # [x, y, theta] or null: the world's own start, else drawn
  random_start: false      # draw the start from the env's RNG even if the world has one
  kind: mixed              # generator for name "random": maze | rooms | mixed
  size: 1.0                # side of a generated world (m), at most 20.48 (2048 x 2048 cells)
  corridor_width: 0.15     # corridors and doors of a generated world (m)
  clutter: 0.3             # furniture and extra openings of a generated world, 0..1
  movers:                  # things that move, added to any world (section 6); none here
    boxes: 0               # boxes sliding back and forth along paths
    doors: 0               # doors that open and close (doorways first, then corridors)
    box_size: 0.05         # side of a box (m)
    box_speed: 0.02        # m/s along its path
    path_length: 0.4       # a box's path end to end, at most (m)
    path_legs: 2           # straight legs of a box's path, at most
    door_width_max: 0.3    # widest gap a door spans (m)
    door_thickness: 0.02   # door panel (m)
    door_speed: 0.05       # of the closing / opening edge (m/s)
    door_period: 20.0      # mean stay open, and shut (s)
    clearance: 0.01        # kept from walls, other movers and the start (m)
robot:                     # Khepera-like 55 mm disc
  radius: 0.0275
  wheel_radius: 0.0075
  axle_length: 0.052
  max_speed: 0.08          # wheel ground speed at action 1.0 (m/s)
  mass: 0.08
  control_dt: 0.1          # simulated seconds per env step
  physics_substeps: 4
sonar:
  n_beams: 24              # evenly spaced, beam 0 forward, counter-clockwise
  max_range: 0.15          # from the body surface; a reading of max_range = no echo
  noise_std: 0.002         # Gaussian range noise (m)
  dropout_prob: 0.0        # probability a reading is lost (reported as no echo)
  cone_angle: 0.0          # full beam opening (rad); > 0 casts rays_per_beam rays
  rays_per_beam: 3
odometry:                  # calibrated to the paper's Fig. 9 (scripts/odometry_figures.py)
  encoder_resolution: 0.0314   # rad per tick (Webots Khepera); 0 = exact
  wheel_scale: 0.915           # actual / nominal mean wheel diameter (systematic)
  wheel_diameter_ratio: 1.0003 # E_d = D_right / D_left (systematic)
  wheelbase_ratio: 0.92        # E_b = actual / nominal axle (systematic; ~ wheel_scale)
  slip_std: 0.003              # relative slip per wheel per step (non-systematic)
  travel_noise_std: 0.001      # wheel travel error std after 1 m rolled, variance ~ distance (m)
grid:                      # the paper's occupancy grid
  resolution: 0.01         # cell side (m), >= 0.001; a grid has at most 4096 x 4096 cells
  margin: 0.25             # belief grid beyond the world's bounds, room for drift (m)
  prior: 0.5               # p(occ) of eq. (1)
  eps: 0.25                # p = eps before the echo, 1 - eps at it
  tail_length: 0.02        # linear fall back to 0.5 behind the echo (m)
  beam_half_angle: 0.1308996938995747  # pi / 24: neighbouring beams just meet
  beam_max_half_width: 0.0275          # the paper: broadened by at most the robot's size
  clamp_min: -4.0          # log-odds clamps, or null
  clamp_max: 4.0
  gamma: 1.0               # decay factor of section 6 (1 = none)
reward:
  explore: 1.0             # newly explored cells, a whole world sums to about 1
  collision: -0.01         # per new contact with an obstacle
  time: 0.0                # per step
coverage_target: 0.99      # terminated when coverage reaches it
observe_map: false         # add "map": (3, 64, 64) uint8 belief occupancy, explored, robot
observe_local_map: false   # add "local_map": (2, 64, 64) uint8 egocentric crop
local_map_size: 64
map_obs_size: 64
