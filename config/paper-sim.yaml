# planepose — the rig of the paper's simulation study (Cui et al., Measurement 2021, section 5.1,
# Table 2), as `planepose montecarlo` runs it: walls 11000 mm apart, the vehicle midway, beams
# 15 deg apart (+-7.5, +-22.5 deg), walls large enough that no spot leaves them, spot 3D noise
# sigma = 2 mm, and a TM baseline observing 8 body points spread over 1 m.
#
# Units: lengths in mm, angles in degrees (keys ending in _deg). Transforms are
# target_from_source (p_target = R * p_source + t, R row-major).
# Frames: world = wall-1 frame (wall 1 is z = 0, x along the wall, y up, z into the room);
# wallK: its surface is z_wall = 0; body: x nose, y up, z lateral; ground: the body frame at the
# zero instant (frames.world_from_ground). The format of every key is in config/README.md.

walls:
  - id: wall1
    world_from_wall:
      translation_mm: [0, 0, 0]
      euler_deg: [0, 0, 0]
    # Spots of the section 5.1 motion stay within x in [847, 11153], y in [197, 7803] mm.
    x_range_mm: [-4000, 16000]
    y_range_mm: [-6000, 14000]
  - id: wall2
    world_from_wall:
      translation_mm: [0, 0, 11000]
      euler_deg: [0, 0, 0]
    x_range_mm: [-4000, 16000]
    y_range_mm: [-6000, 14000]

cameras:
  # One ideal camera 9000 mm behind each wall, facing the wall point (6000, 4000): the whole
  # 20 x 20 m wall maps into the 2048 x 2048 image (about 12.9 mm/px). No distortion, no tilt.
  - id: cam1
    wall: wall1
    address: 127.0.0.1
    serial: SIM-CAM1
    resolution: [2048, 2048]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    trigger: free-run
    link_speed_mbps: 10000      # 419 MB/s of payload: only a 10 GigE link (or loopback) carries it
    packet_size: 8000
    buffers: 64
    intrinsics: {fx: 700, fy: 700, cx: 1023.5, cy: 1023.5}
    distortion: [0, 0, 0, 0, 0]
    camera_from_wall:
      # Looking +z_wall from C = (6000, 4000, -9000): image x = -x_wall, image y = -y_wall.
      rotation:
        - [-1, 0, 0]
        - [0, -1, 0]
        - [0, 0, 1]
      translation_mm: [6000, 4000, 9000]
  - id: cam2
    wall: wall2
    address: 127.0.0.2
    serial: SIM-CAM2
    resolution: [2048, 2048]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    trigger: free-run
    link_speed_mbps: 10000
    packet_size: 8000
    buffers: 64
    intrinsics: {fx: 700, fy: 700, cx: 1023.5, cy: 1023.5}
    distortion: [0, 0, 0, 0, 0]
    camera_from_wall:
      # Looking -z_wall2 from C = (6000, 4000, 9000) in wall-2 frame.
      rotation:
        - [1, 0, 0]
        - [0, -1, 0]
        - [0, 0, -1]
      translation_mm: [-6000, 4000, 9000]

target:
  coplanarity_tolerance_deg: 0.01
  min_disk_angle_deg: 10
  disks:
    - id: A
      center_mm: [0, 0, 100]
      fan:                          # body x-z plane
        normal: [0, 1, 0]
        axis: [0, 0, 1]
        angles_deg: [-22.5, -7.5, 7.5, 22.5]
    - id: B
      center_mm: [0, 0, -100]
      fan:                          # body y-z plane
        normal: [-1, 0, 0]
        axis: [0, 0, 1]
        angles_deg: [-22.5, -7.5, 7.5, 22.5]
  # Feature points of the TM (stereo) baseline: the corners of a 1 m cube about the body origin.
  tm_points_mm:
    - [-500, -500, -500]
    - [500, -500, -500]
    - [-500, 500, -500]
    - [500, 500, -500]
    - [-500, -500, 500]
    - [500, -500, 500]
    - [-500, 500, 500]
    - [500, 500, 500]

frames:
  # The vehicle midway between the walls, body axes parallel to world.
  world_from_ground:
    translation_mm: [6000, 4000, 5500]
    euler_deg: [0, 0, 0]

solver:
  method: pm
  # montecarlo runs both centre methods; the daemon default stays least-squares.
  center: least-squares

simulation:
  spot_sigma_px: 1.5
  spot_peak_dn: 200
  background_dn: 10
  read_noise_dn: 3
  noise_3d_mm: 2                # Table 2: sigma of the 3D spot noise per in-wall axis
  noise_px: 0
  frame_rate_hz: 100
  duration_s: 10
