# planepose — the default rig (docs/rig.md): a coherent version of the set-up of Cui et al.,
# Measurement 2021, served by two simulated GigE Vision cameras (`planepose sim`).
#
# Units: lengths in mm, angles in degrees (keys ending in _deg), times as the key says (_us, _hz).
# Transforms are named target_from_source: p_target = R * p_source + t, R row-major.
# Frames:
#   world = wall-1 frame: wall 1 is the plane z = 0, x along the wall, y up, z into the room.
#   wallK = wall K's frame; its surface is z_wall = 0 (paper eq. 1).
#   body  = vehicle frame: x nose (along the walls), y up, z lateral.
#   ground = the body frame at the zero instant (frames.world_from_ground); poses are reported
#   as ground_from_body.
# The format of every key is in config/README.md.

walls:
  - id: wall1
    # World is defined as the wall-1 frame.
    world_from_wall:
      translation_mm: [0, 0, 0]
      euler_deg: [0, 0, 0]
    # Usable rectangle in wall coordinates; spots outside it are treated as lost.
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]
  - id: wall2
    # Parallel to wall 1, 8000 mm across the room, axes parallel to world.
    world_from_wall:
      translation_mm: [0, 0, 8000]
      euler_deg: [0, 0, 0]
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]

cameras:
  # Both cameras sit behind their (translucent) wall, 4500 mm from it, facing the wall centre
  # with a few degrees of tilt. camera_from_wall maps wall coordinates into the OpenCV camera
  # frame (x right, y down, z forward); its translation is -R * C for the camera centre C in
  # wall coordinates.
  - id: cam1
    wall: wall1
    address: 127.0.0.1          # the simulated camera (loopback, see docs/network.md)
    serial: SIM-CAM1
    resolution: [1280, 1024]    # px, [width, height]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000           # must be shorter than the 10000 us frame period
    gain_db: 0
    trigger: free-run           # simulated cameras free-run on a common 10 ms grid
    link_speed_mbps: 10000      # loopback: 131 MB/s of payload fits easily
    packet_size: 8000           # bytes; large packets halve the loopback CPU cost
    buffers: 64
    # px; pixel origin at the centre of the top-left pixel
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}
    distortion: [-0.05, 0.01, 0.0002, -0.0001, 0]         # OpenCV k1, k2, p1, p2, k3
    camera_from_wall:
      # diag(-1, -1, 1) (looking +z_wall from behind wall 1) tilted by euler [1.5, -2.0, 1.0]
      # deg about the camera's own axes; centre C = (3000, 2000, -4500) mm in wall-1 frame.
      rotation:
        - [-0.999048361, 0.0267818329, -0.0344253732]
        - [-0.026161002, -0.999489128, -0.0183598491]
        - [-0.0348994967, -0.0174417749, 0.999238615]
      translation_mm: [2788.66724, 1994.84194, 4636.15581]
  - id: cam2
    wall: wall2
    address: 127.0.0.2          # second loopback address, inside the network namespace
    serial: SIM-CAM2
    resolution: [1280, 1024]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    gain_db: 0
    trigger: free-run
    link_speed_mbps: 10000
    packet_size: 8000
    buffers: 64
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}
    distortion: [-0.045, 0.008, -0.00015, 0.0001, 0]
    camera_from_wall:
      # diag(1, -1, -1) (looking -z_wall2 from behind wall 2) tilted by euler [-1.0, 1.5, -2.0]
      # deg; centre C = (3000, 2000, 4500) mm in wall-2 frame.
      rotation:
        - [0.999505072, -0.0165283517, -0.0267660978]
        - [-0.0174464259, -0.999254559, -0.0344376089]
        - [-0.0261769483, 0.0348875375, -0.999048361]
      translation_mm: [-2845.01107, 2205.81764, 4504.47339]

target:
  coplanarity_tolerance_deg: 0.01   # a beam further than this from its disk plane is an error
  min_disk_angle_deg: 10            # two disk planes closer than this give no attitude
  disks:
    # Body frame. A fan's beam i points along cos(a_i) * axis + sin(a_i) * (normal x axis).
    - id: A
      center_mm: [0, 0, 100]
      fan:                          # roughly horizontal: the body x-z plane
        normal: [0, 1, 0]
        axis: [0, 0, 1]
        angles_deg: [-7.5, -2.5, 2.5, 7.5]
    - id: B
      center_mm: [0, 0, -100]
      fan:                          # roughly vertical: the body y-z plane
        normal: [-1, 0, 0]
        axis: [0, 0, 1]
        angles_deg: [-7.5, -2.5, 2.5, 7.5]
  # tm_points_mm left out: the TM baseline uses the 8 corners of a 1 m cube about the body origin.

frames:
  # Zero pose: the body origin at the room centre, body axes parallel to world.
  world_from_ground:
    translation_mm: [3000, 2000, 4000]
    euler_deg: [0, 0, 0]

solver:
  method: ml                  # PM, then the maximum-likelihood refinement (pose covariance)
  center: least-squares       # the paper's 1/d weights cost ~1.5x in position RMS
  min_spots_per_disk: 3
  min_plane_conditioning: 0.001
  min_normals_angle_deg: 10
  max_plane_rms_mm: 50

detector:
  spot_sigma_px: 1.5
  threshold_sigma: 5
  min_area_px: 3
  max_area_px: 400
  window_radius_px: 6

pairing:
  tolerance_us: 500           # the simulated cameras fire within ~0.1 ms of each other

lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"   # ttl=0: stays on this machine
  pose_channel: PLANEPOSE_POSE
  spots_channel: PLANEPOSE_SPOTS
  health_channel: PLANEPOSE_HEALTH
  truth_channel: PLANEPOSE_TRUTH

simulation:
  spot_sigma_px: 1.5          # Gaussian spot footprint
  spot_peak_dn: 200
  background_dn: 10
  read_noise_dn: 3
  noise_3d_mm: 2              # montecarlo's default 3D spot noise
  noise_px: 0
  frame_rate_hz: 100
  duration_s: 10
