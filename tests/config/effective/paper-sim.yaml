# planepose effective configuration: every key, defaults filled in. Lengths in mm,
# angles in degrees, rotations as row-major target_from_source matrices.
# Loaded from config/paper-sim.yaml
walls:
  - id: "wall1"
    world_from_wall:
      translation_mm: [0, 0, 0]
      rotation:
        - [1, 0, 0]
        - [0, 1, 0]
        - [0, 0, 1]
    x_range_mm: [-4000, 16000]
    y_range_mm: [-6000, 14000]
  - id: "wall2"
    world_from_wall:
      translation_mm: [0, 0, 11000]
      rotation:
        - [1, 0, 0]
        - [0, 1, 0]
        - [0, 0, 1]
    x_range_mm: [-4000, 16000]
    y_range_mm: [-6000, 14000]
cameras:
  - id: "cam1"
    wall: "wall1"
    address: "127.0.0.1"
    serial: "SIM-CAM1"
    user_id: ""
    resolution: [2048, 2048]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    gain_db: 0
    trigger: free-run
    time_source: latch
    link_speed_mbps: 10000
    packet_size: 8000
    buffers: 64
    binning: 1
    intrinsics: {fx: 700, fy: 700, cx: 1023.5, cy: 1023.5}
    distortion: [0, 0, 0, 0, 0]
    camera_from_wall:
      translation_mm: [6000, 4000, 9000]
      rotation:
        - [-1, 0, 0]
        - [0, -1, 0]
        - [0, 0, 1]
    features: []
  - id: "cam2"
    wall: "wall2"
    address: "127.0.0.2"
    serial: "SIM-CAM2"
    user_id: ""
    resolution: [2048, 2048]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    gain_db: 0
    trigger: free-run
    time_source: latch
    link_speed_mbps: 10000
    packet_size: 8000
    buffers: 64
    binning: 1
    intrinsics: {fx: 700, fy: 700, cx: 1023.5, cy: 1023.5}
    distortion: [0, 0, 0, 0, 0]
    camera_from_wall:
      translation_mm: [-6000, 4000, 9000]
      rotation:
        - [1, 0, 0]
        - [0, -1, 0]
        - [0, 0, -1]
    features: []
target:
  coplanarity_tolerance_deg: 0.01
  min_disk_angle_deg: 10
  disks:
    - id: "A"
      center_mm: [0, 0, 100]
      beams:
        - [-0.3826834323650898, 0, 0.9238795325112867]
        - [-0.13052619222005157, 0, 0.9914448613738104]
        - [0.13052619222005157, 0, 0.9914448613738104]
        - [0.3826834323650898, 0, 0.9238795325112867]
      normal: [0, 1, 0]
    - id: "B"
      center_mm: [0, 0, -100]
      beams:
        - [0, -0.3826834323650898, 0.9238795325112867]
        - [0, -0.13052619222005157, 0.9914448613738104]
        - [0, 0.13052619222005157, 0.9914448613738104]
        - [0, 0.3826834323650898, 0.9238795325112867]
      normal: [-1, 0, 0]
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
  world_from_ground:
    translation_mm: [6000, 4000, 5500]
    rotation:
      - [1, 0, 0]
      - [0, 1, 0]
      - [0, 0, 1]
solver:
  method: pm
  center: least-squares
  min_spots_per_disk: 3
  min_plane_conditioning: 0.001
  min_normals_angle_deg: 10
  max_plane_rms_mm: 50
  ml_max_iterations: 10
  ml_robust_sigma: 3
  ml_outlier_p: 0.0001
  ml_consistency_p: 0.0001
detector:
  spot_sigma_px: 1.5
  threshold_sigma: 5
  min_area_px: 3
  max_area_px: 400
  window_radius_px: 0
  tile_px: 16
  gain_dn_per_e: 0.05
  saturation_dn: 0
  min_sigma_ratio: 0.6
  max_sigma_ratio: 1.35
  max_elongation: 3
  peak_flux_tolerance: 2.5
  track_radius_px: 10
  max_spots: 512
  tolerance_px: 0.0001
  max_iterations: 20
association:
  gate_px: 8
  verify_max_px: 1
  verify_rms_px: 0.4
  min_spots: 6
  fan_tolerance_mm: 25
  fan_angle_tolerance_deg: 0.5
  max_hypotheses: 256
  lost_frames_before_reacquire: 1
pairing:
  tolerance_us: 500
  max_time_uncertainty_us: 100
pipeline:
  queue_capacity: 16
  max_wait_periods: 2.5
  tracking: true
  health_period_s: 1
  thread_priority: 5
rates:
  enabled: true
  angular_jerk_psd: 0.001
  linear_jerk_psd: 1000
  adapt: true
  adapt_gain: 0.1
  adapt_range: 10000
  max_gap_periods: 5
  sigma_without_covariance_deg: 0.01
  sigma_without_covariance_mm: 0.5
acquisition:
  packet_delay_ns: 0
  socket_buffer_bytes: 16777216
  packet_resend: true
  packet_timeout_ms: 5
  frame_retention_ms: 20
  open_timeout_s: 5
  first_frame_timeout_s: 1
  reconnect_initial_s: 0.2
  reconnect_max_s: 5
  rediscover_after_s: 5
  lost_after_periods: 3
  thread_priority: 10
  packet_socket: true
  center_roi: true
  ptp_timescale: tai
  tai_minus_utc_s: 37
  ptp_max_offset_us: 1
  ptp_uncertainty_us: 5
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"
  pose_channel: "PLANEPOSE_POSE"
  spots_channel: "PLANEPOSE_SPOTS"
  health_channel: "PLANEPOSE_HEALTH"
  truth_channel: "PLANEPOSE_TRUTH"
  rig_channel: "PLANEPOSE_RIG"
  source_id: ""
record:
  max_bytes: 0
  min_free_bytes: 1073741824
  rotate_bytes: 1073741824
  queue_frames: 32
  queue_messages: 1024
  flush_period_s: 0.5
  thread_priority: 4
simulation:
  spot_sigma_px: 1.5
  spot_peak_dn: 200
  background_dn: 10
  read_noise_dn: 3
  noise_3d_mm: 2
  noise_px: 0
  frame_rate_hz: 100
  duration_s: 10
  gain_dn_per_e: 0.05
  gradient_dn: [4, 2]
  hot_pixel_fraction: 0
  hot_pixel_dn: 100
  drop_probability: 0
  plumes: {count: 0, radius_px: 60, peak_dn: 150, flicker: 0.5, flicker_hz: 8, speed_px_per_s: 40}
  glints: {count: 0, sigma_px: 0.7, peak_dn: 255, probability: 0.3}
  reflections: {fraction: 0, gain: 0.15, offset_mm: 60, widen: 1.5}
  occlusions: []
