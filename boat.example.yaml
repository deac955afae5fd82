# boat.example.yaml: the real TransBoat for
#   gymnasium.make("TransBoat/Docking-v0", backend="hardware", config="boat.yaml")
# Copy to boat.yaml and edit. Every key is checked: an unknown one is an error that lists the
# valid ones. Protocol and timing: docs/hardware-protocol.md; design: docs/design/hardware.md.

# Options passed to gym.make for the env (keyword arguments given to gym.make override them).
env: {}

# The board driving the four ESCs. Anything serial.serial_for_url opens:
# /dev/ttyACM0, socket://host:port, loop://.
thrusters:
  url: /dev/ttyACM0
  baudrate: 115200
  # Longest wait for the board's boot telemetry after the DTR reset of opening the port [s].
  # null: 3 s for a device path, no wait for socket://, loop:// and /dev/pts/* (emulators).
  reset_wait_s: null

# The board driving the four outrigger servos; null: the thruster board drives them too.
servos:
  url: /dev/ttyACM1
  baudrate: 115200
  reset_wait_s: null

# OptiTrack Motive over NatNet.
mocap:
  server: 192.168.1.10        # the Motive PC: pose frames from any other host are dropped
  local: 192.168.1.20         # this laptop's address on that LAN (the sockets bind to it)
  multicast: 239.255.42.99    # null: unicast
  command_port: 1510
  data_port: 1511
  rigid_body_id: 1            # the boat's rigid body in Motive
  stale_s: 0.1                # no valid frame this long [s] -> pose_stale fault; <= 0.5
  connect_timeout_s: 3.0      # [s], <= 30
  alpha: 0.5                  # alpha-beta velocity filter gains
  beta: 0.1
  time_scale: 1.0             # keep 1 on the boat (the digital twin runs faster)

# The docking magnet behind the ESP8266 (UDP); null: no magnet (tracking tasks).
magnet:
  host: 192.168.4.1
  port: 4210
  timeout_s: 0.05             # per try [s]
  retries: 3                  # tries = retries + 1, then the magnet fault; all the tries
                              # must fit in 2/3 of safety.step_timeout_s
  # Commands are signed (HMAC-SHA256) with the ESP8266's key, >= 16 characters: put it in the
  # environment variable named by key_env (preferred), or here (then keep boat.yaml private).
  key: null
  key_env: TRANSBOAT_MAGNET_KEY

safety:
  sender_rate_hz: 50.0        # the sender thread's fixed rate [Hz], 10..200
  step_timeout_s: null        # step() not called this long [s], <= 1; null: 3 control periods,
                              # >= 0.1 s
  link_timeout_s: 0.15        # no telemetry from a board this long [s] -> link fault;
                              # 2 sender periods .. 0.25 s (the boards' own watchdog)
  geofence_margin_m: 0.6      # the centre stays this far inside the 6 m x 6 m pool [m], 0..2.5
  min_supply_v: 14.0          # supply below this [V] -> low_supply fault (0: off), <= 30; 4S LiPo
  thrust_range_us: [1100, 1900]  # host-side clamp [us]; the boards clamp to 1100-1900 too

# Servo angle [deg] at expansion l = 0 m and l = 0.5 m, each in 0..180.
servo_deg: [0.0, 180.0]

# The run log (samples + <name>.events.jsonl); {time} -> YYYYmmdd-HHMMSS; null: no log.
# Never appended to: a name already taken gets a suffix (boat-...-2.jsonl, -3, ...).
log: runs/boat-{time}.jsonl

# Wall-clock speed-up; 1 on the boat (only the digital twin runs faster); (0, 100].
time_scale: 1.0
