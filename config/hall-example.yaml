# planepose — template for a test hall: the geometry of config/paper-rig.yaml on real GigE Vision
# cameras. Copy it, then replace every value marked HALL with what the hall's survey and the
# camera calibration (`planepose calibrate`) give.
#
# Units: lengths in mm, angles in degrees (keys ending in _deg), times as the key says.
# Transforms are target_from_source (p_target = R * p_source + t, R row-major).
# Frames: world = wall-1 frame (wall 1 is z = 0, x along the wall, y up, z into the room);
# wallK: its surface is z_wall = 0; body: x nose, y up, z lateral; ground: the body frame at the
# zero instant (frames.world_from_ground); poses are reported as ground_from_body.
# The format of every key is in config/README.md.

walls:
  - id: wall1
    world_from_wall:                # world is the wall-1 frame by definition
      translation_mm: [0, 0, 0]
      euler_deg: [0, 0, 0]
    x_range_mm: [0, 6000]           # HALL: the usable (translucent, evenly lit) screen area
    y_range_mm: [0, 4000]
  - id: wall2
    world_from_wall:                # HALL: from the survey of wall 2 against wall 1
      translation_mm: [0, 0, 8000]
      euler_deg: [0, 0, 0]
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]

cameras:
  # Real cameras are found by serial number (or user_id); `address` is left out so that the
  # camera keeps whatever IP its DHCP/persistent setting gives it.
  - id: cam1
    wall: wall1
    serial: "40123456"              # HALL: quoted, so that a serial stays text
    user_id: WALL1                  # optional: the DeviceUserID written to the camera
    # 1280 x 1024 Mono8 at 100 Hz is 131 MB/s of payload, more than one 1 GbE link carries
    # (~115 MB/s): use 2.5/5/10 GigE, or shrink `resolution` to a sensor ROI (the intrinsics
    # must then refer to the ROI's pixels), or bin. The loader rejects a link that is too slow.
    resolution: [1280, 1024]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000               # HALL: short enough that a moving spot does not smear
    gain_db: 0
    trigger: line0                  # hardware trigger on Line0 from the common trigger box:
                                    # both walls expose at the same instant
    # time_source: ptp              # HALL: where the cameras and the host are on one PTP
                                    # master (linuxptp; docs/hall-setup.md); default latch
    link_speed_mbps: 5000           # 5GigE NIC and cable
    packet_size: 9000               # jumbo frames; the NIC and switch need MTU >= 9000
    buffers: 64                     # Aravis buffer pool; 50-100 rides out scheduling hiccups
    # Further GenICam settings of this camera model, applied in order after planepose's own
    # and read back (the syntax of `arv-tool control`; a NAME alone executes a command), e.g.
    # features: ["GevSCBWR=10", "DeviceLinkThroughputLimitMode=Off"]
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}   # HALL: from calibration
    distortion: [-0.05, 0.01, 0.0002, -0.0001, 0]         # HALL: OpenCV k1, k2, p1, p2, k3
    camera_from_wall:               # HALL: from `planepose calibrate` against wall markers
      rotation:
        - [-0.999048361, 0.0267818329, -0.0344253732]
        - [-0.026161002, -0.999489128, -0.0183598491]
        - [-0.0348994967, -0.0174417749, 0.999238615]
      translation_mm: [2788.66724, 1994.84194, 4636.15581]
  - id: cam2
    wall: wall2
    serial: "40123457"
    user_id: WALL2
    resolution: [1280, 1024]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    gain_db: 0
    trigger: line0
    link_speed_mbps: 5000
    packet_size: 9000
    buffers: 64
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}
    distortion: [-0.045, 0.008, -0.00015, 0.0001, 0]
    camera_from_wall:
      rotation:
        - [0.999505072, -0.0165283517, -0.0267660978]
        - [-0.0174464259, -0.999254559, -0.0344376089]
        - [-0.0261769483, 0.0348875375, -0.999048361]
      translation_mm: [-2845.01107, 2205.81764, 4504.47339]

target:
  coplanarity_tolerance_deg: 0.01   # HALL: loosen to the accuracy the disks were measured to
  min_disk_angle_deg: 10
  disks:
    # HALL: the measured beam directions may replace the nominal fans, e.g.
    #   beams: [[-0.1305, 0, 0.9914], ...]  with  normal: [0, 1, 0]
    - id: A
      center_mm: [0, 0, 100]
      fan:
        normal: [0, 1, 0]
        axis: [0, 0, 1]
        angles_deg: [-7.5, -2.5, 2.5, 7.5]
    - id: B
      center_mm: [0, 0, -100]
      fan:
        normal: [-1, 0, 0]
        axis: [0, 0, 1]
        angles_deg: [-7.5, -2.5, 2.5, 7.5]

frames:
  world_from_ground:                # HALL: the vehicle's zero pose from the hall survey
    translation_mm: [3000, 2000, 4000]
    euler_deg: [0, 0, 0]

solver:
  method: ml                  # PM, then the maximum-likelihood refinement (pose covariance)
  center: least-squares

# HALL: the detector's noise model and levels are the real cameras' (8-bit scale; a Mono16
# camera's levels are x 256); left out, the defaults of config/README.md apply.
# detector:
#   gain_dn_per_e: 0.05             # DN per electron at the gain used (camera's EMVA 1288 sheet)
#   saturation_dn: 0                # 0: the format's full scale
#   spot_sigma_px: 1.5              # measure it: planepose spots --config F --camera ID --image F

pairing:
  tolerance_us: 200                 # a common hardware trigger puts frames within microseconds

# acquisition:                      # HALL, with time_source: ptp: the master's timescale
#   ptp_timescale: tai              # tai (GNSS grandmaster), utc or arbitrary
#   tai_minus_utc_s: 37

lcm:
  # ttl=1: the poses reach the star/sun-sensor simulator on the hall network.
  url: "udpm://239.255.76.67:7667?ttl=1"
