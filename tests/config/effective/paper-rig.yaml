# planepose effective configuration: every key, defaults filled in. Lengths in mm,
# angles in degrees, rotations as row-major target_from_source matrices.
# Loaded from config/paper-rig.yaml
walls:
  - id: "wall1"
    world_from_wall:
      translation_mm: [0, 0, 0]
      rotation:
        - [1, 0, 0]
        - [0, 1, 0]
        - [0, 0, 1]
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]
  - id: "wall2"
    world_from_wall:
      translation_mm: [0, 0, 8000]
      rotation:
        - [1, 0, 0]
        - [0, 1, 0]
        - [0, 0, 1]
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]
cameras:
  - id: "cam1"
    wall: "wall1"
    address: "127.0.0.1"
    serial: "SIM-CAM1"
    user_id: ""
    resolution: [1280, 1024]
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
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}
    distortion: [-0.05, 0.01, 0.0002, -0.0001, 0]
    camera_from_wall:
      translation_mm: [2788.66724, 1994.84194, 4636.15581]
      rotation:
        - [-0.9990483607442256, 0.02678183290146949, -0.03442537321094771]
        - [-0.026161002004111145, -0.9994891284625478, -0.01835984910934216]
        - [-0.0348994966785505, -0.017441774898635798, 0.9992386149563922]
    features: []
  - id: "cam2"
    wall: "wall2"
    address: "127.0.0.2"
    serial: "SIM-CAM2"
    user_id: ""
    resolution: [1280, 1024]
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
    intrinsics: {fx: 960, fy: 960, cx: 639.5, cy: 511.5}
    distortion: [-0.045, 0.008, -0.00015, 0.0001, 0]
    camera_from_wall:
      translation_mm: [-2845.01107, 2205.81764, 4504.47339]
      rotation:
        - [0.9995050723231721, -0.016528351695514334, -0.026766097782097598]
        - [-0.017446425907306565, -0.9992545588174131, -0.0344376088844491]
        - [-0.02617694831931896, 0.034887537500471494, -0.9990483607432832]
    features: []
target:
  coplanarity_tolerance_deg: 0.01
  min_disk_angle_deg: 10
  disks:
    - id: "A"
      center_mm: [0, 0, 100]
      beams:
        - [-0.13052619222005157, 0, 0.9914448613738104]
        - [-0.043619387365336, 0, 0.9990482215818578]
        - [0.043619387365336, 0, 0.9990482215818578]
        - [0.13052619222005157, 0, 0.9914448613738104]
      normal: [0, 1, 0]
    - id: "B"
      center_mm: [0, 0, -100]
      beams:
        - [0, -0.13052619222005157, 0.9914448613738104]
        - [0, -0.043619387365336, 0.9990482215818578]
        - [0, 0.043619387365336, 0.9990482215818578]
        - [0, 0.13052619222005157, 0.9914448613738104]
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
    translation_mm: [3000, 2000, 4000]
    rotation:
      - [1, 0, 0]
      - [0, 1, 0]
      - [0, 0, 1]
solver:
  method: ml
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
  window_radius_px: 6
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
