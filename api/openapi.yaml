openapi: 3.1.0
info:
  title: youbot-server
  version: 0.1.0
  summary: REST and WebSocket API of the KUKA youBot pick-and-place server.
  description: |
    Units: SI everywhere (m, s, rad, kg, N, N·m), also on the wire; joint angles in the youBot
    driver / ROS `joint_states` convention (zero at the folded calibration stop). Frames: `world`
    (on the floor, z up), `base_footprint` (under the chassis centre, x forward).

    Each operation's `x-access` says who may call it: `open` (no token), `viewer` (any valid
    token), `operator` (the operator token; the viewer token gets 403).

    Auth: `Authorization: Bearer TOKEN`, or `?token=TOKEN` for browsers and the WebSocket. Two
    roles: the operator token may do everything; the viewer token only reads (and may engage the
    e-stop). Only `GET /api/v1/health` and the dashboard's static files are open. An
    `Authorization` header that is not `Bearer TOKEN` (scheme in any case) is 401. Browsers: a
    request with an `Origin` other than the server's own (or one given with `--allow-origin`) is
    refused with 403 `origin_not_allowed`, and one whose `Host` is a name other than `localhost`,
    the `--host` value or one given with `--allow-host` / `--allow-origin` (DNS rebinding; IP
    literals are always fine) with 403 `host_not_allowed` — API and static files alike. After 20
    failed logins within 60 s an address gets 429.

    Static files: the regular files under the web directory (no symlinks, devices or FIFOs, none
    over 8 MiB, 64 MiB in all), read once at start and served from memory; any other path is 404.
    `HEAD` answers the `GET` headers without a body.

    E-stop: `POST /api/v1/robot/estop` applies the stop on the request's own thread (not at the next
    control cycle) and stores the latch before it answers; a server that stopped latched (even by
    kill -9) comes up latched. Engaging ends the running task (`failed`, code `estop`), cancels
    the queued ones and pauses the queue;
    while latched, `POST /api/v1/tasks` is 409 `estop`. Releasing never starts motion: the queue
    stays paused (also across restarts) until `POST /api/v1/tasks/resume`.

    Bounds a runaway script meets: at most 16 tasks queued (409 `queue_full`, `details.limit`), at
    most 64 colour filters (409 `limit_reached`), the task history a page at a time, scenes of at
    most 200 objects (see `Scene`), one scene load at a time (409 `busy`). Connections: at most the
    descriptor limit less 64; at the cap the oldest idle unauthenticated connection is closed first.
    Requests with ambiguous framing (a `Transfer-Encoding` other than `chunked`, or together with
    `Content-Length`) are 400 and the connection is closed. JSON bodies and stream messages nest
    at most 32 levels (400 `invalid_json`).

    Control: one controller at a time. A direct control command (teleop, arm, gripper) takes a
    control lease for 2 s, renewed by each command; a different client (header `X-Client-Id`, or
    `?client=`) gets 409 with `details.condition = "lease_held"` meanwhile. While the e-stop is
    latched every control command gets 409 `busy` with `condition = "estop"`; while a task runs,
    409 with `condition = "task_running"`.

    Errors always have the shape `Error`. Bodies larger than 1 MiB → 413 `payload_too_large`,
    headers larger than 16 KiB → 431 `header_too_large`; a request must arrive whole within 15 s;
    an idle keep-alive connection is closed after 60 s.

    ## WebSocket stream: `GET /api/v1/stream`

    Upgrade with a valid token (`?token=`, `Authorization`, or — what a browser can do without
    putting the token in a URL that its console prints when the connection fails — the subprotocols
    `youbot.v1, bearer.TOKEN`, answered with `Sec-WebSocket-Protocol: youbot.v1`); without one the
    upgrade is refused with 401 before the handshake completes. The server sends `{"type":"hello","role","topics"}`.
    Client messages are JSON objects: `{"subscribe":["state","tasks","cloud"],"cloud_hz":5}`,
    `{"unsubscribe":["cloud"]}`, `{"cloud_stride":4}` (optional `"id"` echoed in the acknowledgement
    `{"type":"subscribed","state","tasks","cloud_hz","cloud_stride"}`); a bad message gets
    `{"type":"error","error":{code,message,details}}` (the REST error shape).

    Drive commands: `{"teleop":{"vx","vy","wz","ttl"},"id"}` is `POST /api/v1/robot/base/velocity`
    with that body, the connection's token role and its client id (`?client=` on the upgrade URL, or
    `X-Client-Id`), so the same rules hold: a viewer token gets 403 `forbidden`, a latched e-stop 409
    (`condition` `estop`), another client's lease 409 `lease_held`, bounds 422. The answer is
    `{"type":"teleop","id","accepted":true,"expires_in","twist"}`, or
    `{"type":"error","id","status",error}` with the HTTP status the REST call would have had. A
    teleop message carries nothing but `teleop` and `id`.

    - `state` (JSON text, `{"type":"state", ...Robot}`): at 20 Hz, latest-only — if the previous
      state message has not been written yet it is replaced by the newer one.
    - `tasks` (JSON text): `{"type":"task","task":Task}` when a task is queued, starts, changes
      step or ends, and every 0.25 s while it runs (its events and step durations): never dropped.
      While a task runs, also `{"type":"plan","task_id","active":true,"step","time","base_goal":
      {x,y,yaw}|null,"base_path":[[x,y]…],"navigation_mode":"reactive|global_path|arrived|direct|none",
      "target":[x,y,z],"obstacles":[[x,y,age]…],"grasp_obstacles":[[x,y,z]…],"looked_from":[[x,y]…],
      "vantages":[[x,y]…],"given_up":[[x,y]…],"memory":[{"what":"object|release_surface","position":[x,y,z],"confidence"}…],
      "search_phase":"recall|turn|explore" (steps 1 and 7 only)}` at every step
      change and new base goal (moved > 0.05 m or 0.1 rad), else every 0.25 s, latest-only: where the base is being driven (the approach goal, a view pose of the circling,
      the grasp or place stand), the planned base path from the current pose (the A* waypoints when
      the navigator fell back to its global path), the navigator's remembered obstacle points in
      `world` with their age [s] and the obstacle cloud that grasp selection checks against (at most
      1500 points each, thinned evenly), where the search made its full turns, the vantage points it
      chose and what it remembers of the two colours with its confidence (0–1);
      `{"type":"plan","task_id","active":false}` once it ended.
    - `cloud` (binary): the camera's point cloud in `world` at `cloud_hz` (0 < cloud_hz ≤ 15,
      default 5), every `cloud_stride`-th pixel in u and v (an integer 1–16, default 2): the server
      decimates for each client, so a phone can ask for every 8th pixel (1/16 of the bytes) while
      another client gets every second one. Little-endian frame:

      | offset | type | field |
      |---|---|---|
      | 0 | char[4] | magic `YBC1` |
      | 4 | uint32 | point count N |
      | 8 | float64 | robot time [s] |
      | 16 | float32 | scale [m per step] (1 mm unless the cloud is wider than ±32 m) |
      | 20 | float32[3] | origin x, y, z [m] in `world` |
      | 32 | uint32 | flags (0) |
      | 36 | int16[3N] | positions: p = origin + scale · q |
      | 36 + 6N | uint8[3N] | colours r, g, b |

    Limits per client: at most 2 cloud frames queued (older ones are dropped and counted in
    `/metrics`), at most 512 queued control messages and 16 MiB in all — beyond that the client has
    stopped reading and is closed (code 1008), never allowed to grow memory. The server pings an idle
    client and closes a peer that does not answer within 15 s.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
tags:
  - name: system
  - name: kinematics
  - name: robot
  - name: camera
  - name: colours
  - name: tasks
  - name: sim
paths:
  /api/v1/health:
    get:
      tags: [system]
      operationId: getHealth
      x-access: open
      summary: Liveness; open without a token.
      security: []
      responses:
        '200':
          description: The server runs.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
  /metrics:
    get:
      tags: [system]
      operationId: getMetrics
      x-access: viewer
      summary: Prometheus text metrics (requests, latencies, WebSocket clients, dropped frames, control loop, tasks).
      responses:
        '200':
          description: Prometheus exposition format 0.0.4.
          content:
            text/plain: {schema: {type: string}}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/v1/kinematics/fk:
    post:
      tags: [kinematics]
      operationId: forwardKinematics
      x-access: viewer
      summary: TCP pose in world for joint angles and a base pose (any valid token).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/FkRequest'}
      responses:
        '200':
          description: The TCP (grasp centre between the finger pads) in world.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/FkResponse'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/kinematics/ik:
    post:
      tags: [kinematics]
      operationId: inverseKinematics
      x-access: viewer
      summary: Closed-form whole-robot IK with redundancy parameters (any valid token).
      description: |
        `rho2` omitted → chosen by gradient ascent of the seed's objective U (manipulability × joint-limit
        penalty); `rho4` omitted → aligned with the goal from `base` (the current base pose, default the
        origin) so that a vertical tool needs the least base motion. Failures: 422 `unreachable` with
        `details.condition` = `dexterous_workspace` (too high/low for this approach pitch) or `rho2_range`
        (arm extension outside its admissible range), 422 `joint_limit` (`condition` = `joint_limit`).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/IkRequest'}
      responses:
        '200':
          description: Joints and base pose that realise the pose.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/IkResponse'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/robot:
    get:
      tags: [robot]
      operationId: getRobot
      x-access: viewer
      summary: Base pose (ground truth in sim) and odometry, joints, gripper, e-stop, mode, time.
      description: >-
        Built at most once per change of the control loop's state (each cycle, 50 Hz, and at once
        on an e-stop or its release) and served as the same bytes to every request until the next
        change. `ETag` names those bytes; with `If-None-Match` set to it the answer is 304 and no
        body while nothing changed.
      parameters:
        - name: If-None-Match
          in: header
          required: false
          schema: {type: string}
          description: An ETag of an earlier answer (or a list, or `*`).
      responses:
        '200':
          description: The robot now.
          headers:
            ETag: {schema: {type: string}, description: 'The document''s tag (quoted).'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Robot'}
        '304':
          description: Not modified since the answer that had the tag given in If-None-Match (no body).
          headers:
            ETag: {schema: {type: string}}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/v1/robot/base/velocity:
    post:
      tags: [robot]
      operationId: teleopBase
      x-access: operator
      summary: Teleop twist in base_footprint, valid `ttl` s (default 0.15 s, at most 0.5 s); then the base brakes by itself.
      description: >-
        Bounds (never clamped, 422 beyond them) — |(vx, vy)| ≤ 0.3 m/s, |wz| ≤ 1.0 rad/s, 0.01 s ≤ ttl ≤ 0.5 s.
        A command holds until its deadline (`ttl` of robot or wall time after it arrived, whichever
        ends first; each new command replaces the last one and its deadline). Once it lapses the control
        loop ramps the set-point down (3 m/s², 6 rad/s²) and the base brakes: with the default validity it
        is at rest within 0.5 s of the last command, with 0.5 s within 0.3 s of the deadline. A client
        streaming commands (the dashboard: 10 Hz, each valid 0.5 s) tolerates late ones without the base
        braking between them. The same command can be sent on the stream (`{"teleop":{…}}`).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/TeleopCommand'}
      responses:
        '200':
          description: Accepted.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Accepted'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/robot/arm:
    put:
      tags: [robot]
      operationId: moveArm
      x-access: operator
      summary: Arm to joint angles, to a TCP pose in base_footprint (base standing still), or to a named pose.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/ArmCommand'}
      responses:
        '200':
          description: Accepted; the arm moves there at ≤ 90°/s per joint.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Accepted'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/robot/gripper:
    put:
      tags: [robot]
      operationId: setGripper
      x-access: operator
      summary: Gripper opening [m] within its range (robot.gripper.range), or "open"/"closed".
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/GripperCommand'}
      responses:
        '200':
          description: Accepted.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Accepted'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/robot/estop:
    post:
      tags: [robot]
      operationId: engageEstop
      x-access: viewer
      summary: Engage the emergency stop (any valid token, idempotent); applied at once, stored before the answer, cancels tasks and pauses the queue.
      responses:
        '200':
          description: Latched.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/EstopState'}
        '401': {$ref: '#/components/responses/Unauthorized'}
    delete:
      tags: [robot]
      operationId: releaseEstop
      x-access: operator
      summary: Release the latch (operator); motion does not resume by itself and the task queue stays paused until POST /api/v1/tasks/resume.
      responses:
        '200':
          description: Released (or was not engaged).
          content:
            application/json:
              schema: {$ref: '#/components/schemas/EstopState'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
  /api/v1/camera/info:
    get:
      tags: [camera]
      operationId: getCameraInfo
      x-access: viewer
      summary: Intrinsics [px] and the camera's optical-frame pose in world now.
      responses:
        '200':
          description: Camera model.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/CameraInfo'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/rgb.jpg:
    get:
      tags: [camera]
      operationId: getCameraRgb
      x-access: viewer
      summary: The live colour image.
      responses:
        '200':
          description: JPEG image.
          content:
            image/jpeg:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/depth.png:
    get:
      tags: [camera]
      operationId: getCameraDepth
      x-access: viewer
      summary: The live depth image, 16-bit PNG in millimetres along the optical axis (0 = no reading).
      responses:
        '200':
          description: PNG image.
          content:
            image/png:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/mask.png:
    get:
      tags: [camera]
      operationId: getCameraMask
      x-access: viewer
      summary: A colour filter applied to the live image (255 = passes).
      parameters: &maskParams
        - {name: colour, in: query, schema: {type: string}, description: 'Name of a stored filter.'}
        - {name: hue_lo, in: query, schema: {type: number, minimum: 0, maximum: 360}, description: 'Explicit range instead of a name [deg].'}
        - {name: hue_hi, in: query, schema: {type: number, minimum: 0, maximum: 360}}
        - {name: sat_lo, in: query, schema: {type: number, minimum: 0, maximum: 1}}
        - {name: sat_hi, in: query, schema: {type: number, minimum: 0, maximum: 1}}
        - {name: light_lo, in: query, schema: {type: number, minimum: 0, maximum: 1}}
        - {name: light_hi, in: query, schema: {type: number, minimum: 0, maximum: 1}}
      responses:
        '200':
          description: PNG mask.
          content:
            image/png:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/mask.json:
    get:
      tags: [camera]
      operationId: getCameraMaskStats
      x-access: viewer
      summary: Pixel count and centroid of a colour filter on the live image.
      parameters: *maskParams
      responses:
        '200':
          description: Mask statistics.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MaskStats'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/cloud.pcd:
    get:
      tags: [camera]
      operationId: getCameraCloudPcd
      x-access: viewer
      summary: The live point cloud in world [m], PCD v0.7 binary, fields x y z rgb.
      responses:
        '200':
          description: PCD file.
          content:
            application/octet-stream:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/camera/cloud.ply:
    get:
      tags: [camera]
      operationId: getCameraCloudPly
      x-access: viewer
      summary: The live point cloud in world [m], binary little-endian PLY with colours.
      responses:
        '200':
          description: PLY file.
          content:
            application/octet-stream:
              schema: {type: string, contentEncoding: binary}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/colours:
    get:
      tags: [colours]
      operationId: listColours
      x-access: viewer
      summary: Every named colour filter (persisted).
      responses:
        '200':
          description: Filters by name.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ColourList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
  /api/v1/colours/defaults:
    post:
      tags: [colours]
      operationId: restoreDefaultColours
      x-access: operator
      summary: Restore the default filters (red, green, blue, yellow, orange); others are kept.
      responses:
        '200':
          description: All filters now.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ColourList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
  /api/v1/colours/{name}:
    parameters:
      - {name: name, in: path, required: true, schema: {type: string, pattern: '^[a-z0-9_-]{1,32}$'}}
    get:
      tags: [colours]
      operationId: getColour
      x-access: viewer
      summary: One filter.
      responses:
        '200':
          description: The filter.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/NamedColourFilter'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    put:
      tags: [colours]
      operationId: putColour
      x-access: operator
      summary: Create or replace a filter (acknowledged only after it is on disk).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/ColourFilter'}
      responses:
        '200':
          description: Stored.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/NamedColourFilter'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '422': {$ref: '#/components/responses/Unprocessable'}
    delete:
      tags: [colours]
      operationId: deleteColour
      x-access: operator
      summary: Delete a filter.
      responses:
        '200':
          description: Deleted.
          content:
            application/json:
              schema: {type: object, required: [deleted], properties: {deleted: {type: string}}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/colours/{name}/sample:
    parameters:
      - {name: name, in: path, required: true, schema: {type: string, pattern: '^[a-z0-9_-]{1,32}$'}}
    post:
      tags: [colours]
      operationId: sampleColour
      x-access: operator
      summary: Fit a filter from the live image at pixel (u, v); stored unless it is a preview.
      description: >-
        Without `region`: the filter covering every pixel of a disc of `radius` px around (u, v),
        stored at once (the first API; one click on a small object takes floor pixels too). With
        `"region": true`: the region grown from the clicked pixel over connected pixels of a similar
        colour (same hue angle in CIE Lab within `tolerance` degrees and at least a quarter of the
        seed's chroma, any lightness — an object's lit and shaded faces, not the grey floor or its
        shadows; for a grey seed a Lab distance within `tolerance`), fitted with robust statistics
        (5th–95th percentiles, widened by 6° and 0.06). With `"preview": true` nothing is stored: the
        answer says what the filter would match (`pixels`, `fraction` of the image, `region_pixels`,
        `region_matched`), and `PUT /colours/{name}` stores it (`POST /colours/{name}/undo` puts back
        what a save replaced).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [u, v]
              properties:
                u: {type: number, minimum: 0, description: 'Column [px].'}
                v: {type: number, minimum: 0, description: 'Row [px].'}
                radius: {type: number, minimum: 0, maximum: 50, default: 3, description: 'Disc radius [px] (without region only).'}
                region: {type: boolean, default: false, description: 'Fit the region grown from (u, v).'}
                tolerance: {type: number, minimum: 1, maximum: 100, default: 20, description: 'Region growing: hue angle [deg] (Lab distance for a grey seed). With region only.'}
                preview: {type: boolean, default: false, description: 'Do not store (with region only).'}
      responses:
        '200':
          description: The fitted filter (stored unless preview).
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: '#/components/schemas/NamedColourFilter'}
                  - type: object
                    properties:
                      stored: {type: boolean}
                      tolerance: {type: number}
                      pixels: {type: integer, description: 'Pixels of the whole image the filter passes.'}
                      fraction: {type: number, description: 'pixels / image pixels (0–1).'}
                      region_pixels: {type: integer, description: 'Pixels of the grown region.'}
                      region_matched: {type: integer, description: 'Region pixels the filter passes.'}
                      width: {type: integer}
                      height: {type: integer}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '422': {$ref: '#/components/responses/Unprocessable'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /api/v1/colours/{name}/undo:
    parameters:
      - {name: name, in: path, required: true, schema: {type: string, pattern: '^[a-z0-9_-]{1,32}$'}}
    post:
      tags: [colours]
      operationId: undoColour
      x-access: operator
      summary: Undo the last change of a colour (a save, a stored sample or a delete).
      description: >-
        The server keeps, per name, the filter its last change replaced (in memory since the start,
        one step): undo stores it again, or deletes a name that the change created. A second undo
        is 404 (`condition` `nothing_to_undo`) until the next change. Installing or restoring the
        defaults is no change to undo.
      responses:
        '200':
          description: Undone.
          content:
            application/json:
              schema:
                type: object
                required: [name, restored, deleted]
                properties:
                  name: {type: string}
                  restored: {oneOf: [{$ref: '#/components/schemas/ColourFilterOut'}, {type: 'null'}], description: 'The filter stored now; null if the name was removed.'}
                  deleted: {type: boolean}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/tasks:
    get:
      tags: [tasks]
      operationId: listTasks
      x-access: viewer
      summary: A page of the task history, oldest first (history persists across restarts).
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 200, default: 100}, description: 'The newest this many tasks (with id < before).'}
        - {name: before, in: query, schema: {type: integer, minimum: 1}, description: 'Only tasks with a smaller id (the previous page''s next_before).'}
      responses:
        '200':
          description: Tasks.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/TaskList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '422': {$ref: '#/components/responses/Unprocessable'}
    post:
      tags: [tasks]
      operationId: createTask
      x-access: operator
      summary: Queue a pick-and-place task; tasks run one at a time, first in first out.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/TaskRequest'}
      responses:
        '202':
          description: Queued.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Task'}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/tasks/resume:
    post:
      tags: [tasks]
      operationId: resumeTasks
      x-access: operator
      summary: Resume the task queue after an e-stop (the queue stays paused after a release, also across restarts); 409 `estop` while the e-stop is latched.
      responses:
        '200':
          description: The queue runs again.
          content:
            application/json:
              schema:
                type: object
                required: [queue]
                properties:
                  queue: {const: running}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '409': {$ref: '#/components/responses/Conflict'}
  /api/v1/tasks/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      tags: [tasks]
      operationId: getTask
      x-access: viewer
      summary: One task.
      responses:
        '200':
          description: The task.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Task'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/tasks/{id}/cancel:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    post:
      tags: [tasks]
      operationId: cancelTask
      x-access: operator
      summary: Cancel a queued or running task; the robot is brought to rest. Answers at once.
      responses:
        '200':
          description: A queued task, now cancelled.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Task'}
        '202':
          description: >-
            A running task, asked to end: it still says `running`, with `cancel_requested: true`;
            the control loop ends it at its next cycle (the robot brought to rest) and the end
            (`cancelled`, or `failed` if it failed first) comes on the stream's `tasks` topic and
            from `GET /api/v1/tasks/{id}`.
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Task'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
  /api/v1/sim/scene:
    get:
      tags: [sim]
      operationId: getScene
      x-access: viewer
      summary: The scene with ground-truth object poses now (404 on the real robot).
      responses:
        '200':
          description: Scene JSON (contracts' format) plus `time` [s].
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Scene'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
    put:
      tags: [sim]
      operationId: putScene
      x-access: operator
      summary: Load a scene (cancels tasks, resets the robot); a scene the simulator cannot build is refused with 422.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Scene'}
      responses:
        '200':
          description: Loaded.
          content:
            application/json:
              schema: {type: object, required: [loaded, objects], properties: {loaded: {type: string}, objects: {type: integer}}}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/Conflict'}
        '422': {$ref: '#/components/responses/Unprocessable'}
  /api/v1/sim/reset:
    post:
      tags: [sim]
      operationId: resetSim
      x-access: operator
      summary: Back to the loaded scene's start (cancels tasks).
      responses:
        '200':
          description: Reset.
          content:
            application/json:
              schema: {type: object, required: [reset], properties: {reset: {type: boolean}}}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
  /api/v1/sim/objects/{id}/pose:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    put:
      tags: [sim]
      operationId: moveSimObject
      x-access: operator
      summary: Teleport a free object (tests, demos).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [pose]
              properties: {pose: {$ref: '#/components/schemas/Pose'}}
      responses:
        '200':
          description: Moved.
          content:
            application/json:
              schema: {type: object, required: [id, pose], properties: {id: {type: string}, pose: {$ref: '#/components/schemas/PoseOut'}}}
        '400': {$ref: '#/components/responses/InvalidJson'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '422': {$ref: '#/components/responses/Unprocessable'}
components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
  responses:
    InvalidJson:
      description: 'Malformed JSON, invalid UTF-8 or nesting deeper than 32 (`invalid_json`); malformed HTTP (`bad_request`).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unauthorized:
      description: 'No or invalid token (`unauthorized`).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Forbidden:
      description: 'Viewer token on a control endpoint (`forbidden`), or a foreign browser Origin (`origin_not_allowed`).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    NotFound:
      description: 'Unknown resource (`not_found`).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Conflict:
      description: 'Wrong state: `busy` (details.condition is `estop`, `lease_held` or `task_running`), `estop` (a task submitted or the queue resumed while the e-stop is latched), `queue_full` or `limit_reached` (details.limit).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unprocessable:
      description: 'Schema violation (`invalid_request`, details.field names the field), or the robot cannot (`unreachable`, `joint_limit`, `no_grasp`, `no_path`; details.condition).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
    Unavailable:
      description: 'Hardware fault or the control loop did not answer (`hardware_fault`).'
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    Error:
      type: object
      additionalProperties: false
      required: [error]
      properties:
        error:
          type: object
          additionalProperties: false
          required: [code, message, details]
          properties:
            code: {type: string, pattern: '^[a-z_]+$', description: 'snake_case, e.g. invalid_json, invalid_request, unauthorized, forbidden, not_found, method_not_allowed, busy, unreachable, joint_limit, no_grasp, no_path, payload_too_large, header_too_large, too_many_requests, hardware_fault, internal.'}
            message: {type: string}
            details:
              type: object
              properties:
                field: {type: string, description: 'The offending request field (invalid_request).'}
                condition: {type: string, description: 'The violated condition (unreachable, busy, ...).'}
    Health:
      type: object
      required: [status, backend, version]
      properties:
        status: {const: ok}
        backend: {enum: [sim, ros]}
        version: {type: string}
    Vec3:
      type: array
      items: {type: number}
      minItems: 3
      maxItems: 3
    Joints:
      type: array
      description: Arm joint angles q1..q5 [rad], driver convention.
      items: {type: number}
      minItems: 5
      maxItems: 5
    Pose2d:
      type: object
      additionalProperties: false
      description: Planar pose of base_footprint in world.
      properties:
        x: {type: number, description: '[m]'}
        y: {type: number, description: '[m]'}
        yaw: {type: number, description: '[rad]'}
    Pose:
      type: object
      additionalProperties: false
      required: [position]
      description: Position [m] and either roll-pitch-yaw [rad] (R = Rz·Ry·Rx) or a rotation matrix (rows).
      properties:
        position: {$ref: '#/components/schemas/Vec3'}
        rpy: {$ref: '#/components/schemas/Vec3'}
        rotation:
          type: array
          minItems: 3
          maxItems: 3
          items: {$ref: '#/components/schemas/Vec3'}
    PoseOut:
      type: object
      required: [position, rotation, rpy]
      properties:
        position: {$ref: '#/components/schemas/Vec3'}
        rotation: {type: array, minItems: 3, maxItems: 3, items: {$ref: '#/components/schemas/Vec3'}}
        rpy: {$ref: '#/components/schemas/Vec3'}
    FkRequest:
      type: object
      additionalProperties: false
      required: [joints]
      properties:
        joints: {$ref: '#/components/schemas/Joints'}
        base: {$ref: '#/components/schemas/Pose2d'}
    FkResponse:
      type: object
      required: [tcp, frame, within_limits]
      properties:
        tcp: {$ref: '#/components/schemas/PoseOut'}
        frame: {const: world}
        within_limits: {type: boolean}
    Redundancy:
      type: object
      additionalProperties: false
      properties:
        rho1: {type: number, description: 'Arm plane relative to the base x axis [rad] (0 = straight ahead).'}
        rho2: {type: number, description: 'Arm extension: horizontal joint-2 axis → TCP distance along the arm plane [m]; omitted = optimised.'}
        rho3: {enum: [1, -1], description: '+1 elbow up, -1 elbow down.'}
        rho4: {type: number, description: 'Arm plane heading in world for a vertical tool [rad]; omitted = aligned with the goal.'}
        flipped: {type: boolean, description: 'Approach branch (plane turned by π).'}
    IkRequest:
      type: object
      additionalProperties: false
      required: [pose]
      properties:
        pose: {$ref: '#/components/schemas/Pose'}
        redundancy: {$ref: '#/components/schemas/Redundancy'}
        base: {$ref: '#/components/schemas/Pose2d'}
    IkResponse:
      type: object
      required: [joints, base, redundancy, rho2_optimised, manipulability, objective, tcp]
      properties:
        joints: {$ref: '#/components/schemas/Joints'}
        base: {$ref: '#/components/schemas/Pose2d'}
        redundancy: {$ref: '#/components/schemas/Redundancy'}
        rho2_optimised: {type: boolean}
        manipulability: {type: number, description: 'Whole-robot translational manipulability (3.4).'}
        objective: {type: number, description: 'U (3.11).'}
        tcp: {$ref: '#/components/schemas/PoseOut'}
    Twist:
      type: object
      additionalProperties: false
      properties:
        vx: {type: number, description: '[m/s] forward'}
        vy: {type: number, description: '[m/s] left'}
        wz: {type: number, description: '[rad/s] counter-clockwise'}
    TeleopCommand:
      type: object
      additionalProperties: false
      properties:
        vx: {type: number, description: '[m/s] forward (default 0)'}
        vy: {type: number, description: '[m/s] left (default 0)'}
        wz: {type: number, description: '[rad/s] counter-clockwise (default 0)'}
        ttl: {type: number, minimum: 0.01, maximum: 0.5, description: 'How long the command holds [s] (default 0.15).'}
    ArmCommand:
      type: object
      additionalProperties: false
      minProperties: 1
      maxProperties: 1
      properties:
        joints: {$ref: '#/components/schemas/Joints'}
        pose: {$ref: '#/components/schemas/Pose'}
        named: {enum: [folded, candle, camera_clear, home]}
    GripperCommand:
      type: object
      additionalProperties: false
      minProperties: 1
      maxProperties: 1
      properties:
        opening: {type: number, description: 'Distance between the finger pads [m].'}
        state: {enum: [open, closed]}
    Accepted:
      type: object
      required: [accepted]
      properties:
        accepted: {const: true}
        expires_in: {type: number, description: '[s]'}
        twist: {$ref: '#/components/schemas/Twist'}
        joints: {$ref: '#/components/schemas/Joints'}
        opening: {type: number}
    EstopState:
      type: object
      required: [estop]
      properties:
        estop: {type: boolean}
        already_engaged: {type: boolean}
        was_engaged: {type: boolean}
        queue: {enum: [running, paused], description: 'After a release: the task queue (paused until resumed).'}
    Robot:
      type: object
      required: [backend, time, mode, estop, base, arm, gripper, fault]
      properties:
        type: {const: state, description: 'Only in stream messages.'}
        backend: {enum: [sim, ros]}
        time: {type: number, description: 'Robot time [s].'}
        mode: {enum: [starting, idle, teleop, direct, task, estop, fault]}
        estop: {type: boolean}
        base:
          type: object
          required: [pose, pose_source, odometry, velocity]
          properties:
            pose: {$ref: '#/components/schemas/Pose2d'}
            pose_source: {enum: [ground_truth, odometry]}
            odometry: {$ref: '#/components/schemas/Pose2d'}
            velocity: {$ref: '#/components/schemas/Twist'}
            setpoint: {$ref: '#/components/schemas/Twist', description: 'The twist the control loop commanded last (teleop after its ramps) [m/s, rad/s].'}
            teleop_expires_in: {type: number, description: 'Robot time [s] the last teleop command still holds; 0 once it lapsed.'}
        arm:
          type: object
          required: [joints, velocities, torques, tcp]
          properties:
            joints: {$ref: '#/components/schemas/Joints'}
            velocities: {type: array, items: {type: number}, minItems: 5, maxItems: 5, description: '[rad/s]'}
            torques: {type: array, items: {type: number}, minItems: 5, maxItems: 5, description: '[N·m]'}
            tcp: {$ref: '#/components/schemas/PoseOut'}
        gripper:
          type: object
          required: [opening, holding, range]
          properties:
            opening: {type: number, description: '[m]'}
            holding: {type: boolean}
            range: {type: array, items: {type: number}, minItems: 2, maxItems: 2, description: '[m]'}
        fault:
          oneOf:
            - {type: 'null'}
            - {type: object, required: [message], properties: {message: {type: string}}}
        lease_holder: {type: [string, 'null']}
        queue: {enum: [running, paused], description: 'The task queue: paused after an e-stop until POST /api/v1/tasks/resume.'}
        estop_latency:
          description: 'The last engagement that latched the e-stop: from the request reaching the server to the zero set-point applied [s], in wall and robot time (robot time from the last state read before the request).'
          oneOf:
            - {type: 'null'}
            - type: object
              required: [count, wall, robot]
              properties:
                count: {type: integer}
                wall: {type: number}
                robot: {type: number}
        watchdog:
          type: object
          description: 'Control-loop stalls: cycles that took longer than 0.25 s of wall time (the loop reports fault while one lasts).'
          properties:
            stalls: {type: integer}
            last_stall_seconds: {type: number}
            stalled_in: {type: [string, 'null'], description: 'What the loop is doing during a stall now (job, commands, spin, task, publish).'}
        limits:
          type: object
          description: 'GET /robot only: the bounds the server enforces (teleop [m/s, rad/s, s], joints [rad]).'
          properties:
            teleop_max_speed: {type: number}
            teleop_max_yaw_rate: {type: number}
            teleop_ttl: {type: number, description: 'Default validity of a teleop command [s].'}
            teleop_max_ttl: {type: number, description: 'Longest validity a teleop command may ask for [s].'}
            lease_ttl: {type: number}
            joint_min: {$ref: '#/components/schemas/Joints'}
            joint_max: {$ref: '#/components/schemas/Joints'}
    CameraInfo:
      type: object
      required: [time, width, height, fx, fy, cx, cy, pose, frame]
      properties:
        time: {type: number}
        width: {type: integer}
        height: {type: integer}
        fx: {type: number}
        fy: {type: number}
        cx: {type: number}
        cy: {type: number}
        pose: {$ref: '#/components/schemas/PoseOut'}
        frame: {const: world}
    ColourFilter:
      type: object
      additionalProperties: false
      required: [hue, saturation, lightness]
      description: HSL ranges; hue in degrees 0–360 (lo > hi wraps through 0), the others 0–1.
      properties:
        hue: {type: array, items: {type: number, minimum: 0, maximum: 360}, minItems: 2, maxItems: 2}
        saturation: {type: array, items: {type: number, minimum: 0, maximum: 1}, minItems: 2, maxItems: 2}
        lightness: {type: array, items: {type: number, minimum: 0, maximum: 1}, minItems: 2, maxItems: 2}
    NamedColourFilter:
      allOf:
        - {$ref: '#/components/schemas/ColourFilterOut'}
        - type: object
          required: [name]
          properties:
            name: {type: string}
            samples: {type: integer}
    ColourFilterOut:
      type: object
      required: [hue, saturation, lightness]
      properties:
        hue: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        saturation: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        lightness: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
    ColourList:
      type: object
      required: [colours]
      properties:
        colours:
          type: object
          additionalProperties: {$ref: '#/components/schemas/ColourFilterOut'}
    MaskStats:
      type: object
      required: [pixels, fraction, width, height, centroid, filter]
      properties:
        pixels: {type: integer}
        fraction: {type: number}
        width: {type: integer}
        height: {type: integer}
        centroid:
          oneOf:
            - {type: 'null'}
            - {type: object, required: [u, v], properties: {u: {type: number}, v: {type: number}}}
        filter: {$ref: '#/components/schemas/ColourFilterOut'}
    TaskRequest:
      type: object
      additionalProperties: false
      required: [object_colour, release_colour]
      properties:
        object_colour: {type: string, description: 'Name of a stored colour filter.'}
        release_colour: {type: string, description: 'Name of a stored colour filter.'}
    Task:
      type: object
      required: [id, object_colour, release_colour, status, step, step_name, created_at, started_at, finished_at, error, events]
      properties:
        id: {type: [string, integer]}
        object_colour: {type: string}
        release_colour: {type: string}
        status: {enum: [queued, running, succeeded, failed, cancelled]}
        step: {type: integer, minimum: 0, maximum: 12, description: 'Seed section 6.2: 0 start, 1–6 pick, 7–12 place.'}
        step_name: {enum: [start, find_object, approach_object, circle_object, grasp_synthesis, plan_grasp, grasp, find_release_surface, approach_release_surface, circle_release_surface, placing, plan_place, place], description: 'The name of `step` (TaskList.steps: the engine''s table).'}
        created_at: {type: [number, string]}
        started_at: {type: [number, string, 'null']}
        finished_at: {type: [number, string, 'null']}
        error:
          oneOf:
            - {type: 'null'}
            - {type: object, required: [code, message], properties: {code: {type: string}, message: {type: string}}}
        events:
          type: array
          items:
            type: object
            required: [time, step, message]
            properties:
              time: {type: number}
              step: {type: integer}
              message: {type: string}
        cancel_requested: {type: boolean, description: 'Set once a cancel was asked while it ran (POST /api/v1/tasks/{id}/cancel → 202); the task then ends at the next control cycle.'}
        result: {type: [object, 'null'], description: 'Duration (simulated s; with faithful time it includes the thinking: think_seconds of robot time waited for perception and planning answers, perception_wall_seconds of wall time they took; step_durations and step_think_seconds: per step name, the robot time spent in it and, of that, the time it waited for its answers), base travel [m], admissible grasps, chosen grasp, grasp_candidates (the 12 best-ranked feasible grasps, or the admissible ones when none is feasible: position, approach, closing, opening, vertical, feasible, score), placing pose; search: where steps 1 and 7 looked (looked_from: poses [x, y, yaw] of each full turn; vantages: the points explored (reached, or being driven to); given_up: the points chosen and given up on (no way there, not reached in time), which do not count against the vantages bound and have a bound of their own; recalls and recalled_found: searches that went first to a remembered sighting and saw it there; explore_distance [m], explore_seconds [s] and the bounds they keep: vantages, distance, seconds, radius) and memory (what was seen of the object colour and the release colour in W: position, points, sightings, misses, first_seen, last_seen [s robot time], confidence 0–1).'}
    TaskList:
      type: object
      required: [tasks, next_before, queue, steps]
      properties:
        tasks: {type: array, items: {$ref: '#/components/schemas/Task'}}
        next_before: {type: [integer, 'null'], description: 'Pass as `before` for the next older page; null when this page reaches the oldest task.'}
        queue: {enum: [running, paused], description: 'paused: after an e-stop, until POST /api/v1/tasks/resume.'}
        steps:
          type: array
          description: 'The task chart as the engine declares it (engine TaskSteps()): one row per step, in order; the dashboard draws its step list from it.'
          minItems: 13
          maxItems: 13
          items:
            type: object
            additionalProperties: false
            required: [step, name, navigates, carrying, summary]
            properties:
              step: {type: integer, minimum: 0, maximum: 12}
              name: {enum: [start, find_object, approach_object, circle_object, grasp_synthesis, plan_grasp, grasp, find_release_surface, approach_release_surface, circle_release_surface, placing, plan_place, place]}
              navigates: {type: boolean, description: 'Drives the base to find or reach a target (the navigation timeout; looks beside the motion).'}
              carrying: {type: boolean, description: 'The object is in the gripper (the place half).'}
              summary: {type: string}
    Scene:
      type: object
      description: 'The contracts'' scene JSON (robot, objects with shapes box/sphere/cylinder/prism/compound, lighting, floor); no objects = an empty floor. Bounds: at most 200 objects and 16 parts per compound; sizes, radii and lengths 0.001-20 m; positions |x|, |y| <= 50 m, z <= 10 m, nothing below the floor; masses 0.0001-1000 kg (a free object''s default mass, 500 kg/m³, too); friction 0-10.'
      properties:
        name: {type: string}
        robot: {type: object}
        objects: {type: array, items: {type: object}}
        lighting: {type: object}
        floor: {type: object}
        time: {type: number}
