# Parameters of the sss_canonical node (docs/spec.md section 3), for a typical 2 x 4096-sample sidescan:
# 0.03 m slant resolution (1500 m/s sound speed, 25 kHz sample rate) and ~123 m range per side.
# The same file feeds `sss-canonical replay --params`. The values below are the defaults.
sss_canonical:
  ros__parameters:
    # --- the sonar ---------------------------------------------------------------------------
    slant_resolution: 0.03      # m per sample = sound speed / (2 * sample rate); [1e-5, 10]
    first_sample_range: 0.0     # m at the near edge of sample 0 (blanking / delay); [0, 1000]
    beam_width_deg: 60.0        # one-way -3 dB vertical beam width, deg; [0.1, 179.9]
    depression_deg: 30.0        # beam axis below horizontal, deg; [0, 90]
    # --- the canonical grid and corrections --------------------------------------------------
    ground_resolution: 0.05     # m per canonical bin; [1e-4, 100]
    max_ground_range: 0.0       # m per side; 0 = the slant range of the first ping; [0, 10000]
    lambertian_law: adaptive    # none | cos | cos2 | cot | adaptive (cos2: the paper's; config/paper.yaml)
    beam_correction: true       # divide by the two-way beam pattern
    nadir_angle_deg: 30.0       # incidence below which the seafloor is dropped, deg; [0, 89.9]
    adaptive_window: 50         # pings the adaptive law learns over (lambertian_law: adaptive)
    # --- inputs ------------------------------------------------------------------------------
    altitude_type: float32      # float32 | float64 (std_msgs, stamped on arrival) | range
    max_altitude_age: 1.0       # s the newest altitude may be held for later pings; [0, 3600]
    altitude_source: topic_then_sonar  # topic | sonar (first seafloor return) | topic_then_sonar
    sonar_calibration: true     # topic_then_sonar: the sonar's model learns from the topic
    sonar_bridge_time: 2.0      # s a failed sonar pick is bridged from confident ones; [0, 60]
    input_layout: row           # row: one display row | rows: height 2, port then starboard
    # --- pose and attitude (docs/spec.md section 6.1) ---------------------------------------
    pose_topic: ""              # the vehicle's pose; empty: none (pings carry no pose)
    pose_type: odometry         # odometry (nav_msgs/Odometry) | pose_stamped (geometry_msgs)
    max_pose_age: 1.0           # s the newest pose may be held for later pings; [0, 3600]
    use_attitude: true          # tilt each side's beam pattern by the pose's roll
    world_frame: map            # TF frame of the poses out when theirs is none (XTF, EPSG:...)
    # --- the waterfall -----------------------------------------------------------------------
    waterfall_height: 500       # pings shown, newest on top; [1, 20000]
    waterfall_rate: 2.0         # Hz, published only when it changed; [0.01, 100]
    publish_cloud: true         # sss/canonical/cloud: PointCloud2 of each ping (node only)
    # --- QoS (read at start only): inputs are best-effort sensor data, outputs reliable ------
    # qos_overrides:
    #   /sss/raw:
    #     subscription:
    #       reliability: reliable
    #       depth: 50
