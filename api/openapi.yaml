openapi: 3.0.3
info:
  title: reorient experiment server
  version: 0.1.0
  description: |
    REST API of `reorient serve`. Every experiment is a job: a kind and a JSON config, run as
    its own process. JSON unless stated. Errors are RFC 9457 problem documents
    (`application/problem+json`) with `type`, `title`, `status`, `detail` and, for validation
    errors, the `field` path (`config.num_points`) of the first problem and `errors`, every
    problem of the spec with its field. A job's file fields (meshes, checkpoints, datasets;
    `"format": "path"` in a kind's schema) must lie in the server's data directory, its
    configs/ or models/ folder or a folder given with `--allow-path`; others are refused (403).

    Security: the server binds 127.0.0.1 by default. With `--token T`, every request except
    `/api/health` and the dashboard files needs `Authorization: Bearer T` (read-only requests
    too unless `--public-read`); GET requests may pass `?access_token=T` instead (EventSource
    cannot set headers). The Host header must name the server (localhost, 127.0.0.1, [::1], the
    bound host or an `--allow-host` name, with the port) and a browser Origin on a mutating
    request must be the server itself. Request bodies are limited to 1 MiB.

    States of a job: queued -> running -> succeeded | failed | cancelled | interrupted.
    `interrupted`: the job process was gone when the server restarted; it, `failed` and
    `cancelled` jobs can be resumed from their last checkpoint.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
paths:
  /api/health:
    get:
      summary: Liveness, scheduler and stream counts (never needs the token)
      operationId: getHealth
      security: []
      responses:
        '200':
          description: The server is up
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
        '405': {$ref: '#/components/responses/Problem'}
  /api/version:
    get:
      summary: Name, version, libtorch version and build type
      operationId: getVersion
      responses:
        '200':
          description: Version information
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Version'}
        '401': {$ref: '#/components/responses/Problem'}
  /api/kinds:
    get:
      summary: Every job kind with its description, JSON schema and defaults
      operationId: listKinds
      responses:
        '200':
          description: The kinds of this build
          content:
            application/json:
              schema:
                type: array
                items: {$ref: '#/components/schemas/Kind'}
        '401': {$ref: '#/components/responses/Problem'}
  /api/presets:
    get:
      summary: The preset specs of the server's configs directory (configs/*.json)
      operationId: listPresets
      responses:
        '200':
          description: Each preset with its spec, or the reason it is not valid
          content:
            application/json:
              schema:
                type: object
                properties:
                  presets:
                    type: array
                    items:
                      type: object
                      properties:
                        name: {type: string, example: encoder_train_small}
                        file: {type: string}
                        spec: {$ref: '#/components/schemas/Spec'}
                        error: {type: string}
        '401': {$ref: '#/components/responses/Problem'}
  /api/jobs:
    get:
      summary: Jobs, newest first
      operationId: listJobs
      parameters:
        - {name: state, in: query, schema: {$ref: '#/components/schemas/State'}}
        - {name: kind, in: query, schema: {type: string, maxLength: 200}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 100}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
      responses:
        '200':
          description: One page of jobs
          content:
            application/json:
              schema: {$ref: '#/components/schemas/JobList'}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
    post:
      summary: Submit a job
      description: |
        The body is a spec. It is validated against the kind's config schema (unknown keys,
        wrong types and out-of-range values are 422, every problem at once, each with its field
        path), its file fields are checked against the allowed folders (403 naming the field
        and the folders), resolved (defaults filled in) and queued. With an `Idempotency-Key`, repeating the request with the same
        body (compared as canonical JSON) returns the same job with 200; the same key with
        another body is 422. A kind that takes controls (`sim.interactive`) answers with the
        job's `control_token`, here only (and in a replay of the same Idempotency-Key): GET
        never returns it.
      operationId: submitJob
      parameters:
        - name: Idempotency-Key
          in: header
          schema: {type: string, minLength: 1, maxLength: 200}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Spec'}
      responses:
        '201':
          description: Queued
          headers:
            Location: {schema: {type: string}, description: The job's URL}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Created'}
        '200':
          description: The job an earlier request with the same Idempotency-Key created
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Created'}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
        '403': {$ref: '#/components/responses/Problem'}
        '413': {$ref: '#/components/responses/Problem'}
        '415': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: One job, with its metric series
      operationId: getJob
      responses:
        '200':
          description: The job
          content:
            application/json:
              schema: {$ref: '#/components/schemas/JobDetail'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
    delete:
      summary: Delete a finished job, its store rows and its run directory
      operationId: deleteJob
      responses:
        '200':
          description: Deleted
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: integer}
                  deleted: {type: boolean}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/cancel:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      summary: Cancel a job
      description: |
        A queued job is cancelled at once (200). A running job is sent SIGTERM (it checkpoints
        and stops) and SIGKILL after the server's grace period (`--grace`, default 10 s); the
        answer is 202 and the job ends `cancelled`. A finished job is 409.
      operationId: cancelJob
      responses:
        '200':
          description: The queued job is cancelled
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Transition'}
        '202':
          description: Cancellation of the running job requested
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Transition'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/resume:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      summary: Re-queue an interrupted, failed or cancelled job from its last checkpoint
      description: |
        The job keeps its id, events and run directory; `attempt` grows by one and the job
        process receives `resume_from` = the newest checkpoint the job announced (an artifact
        under `checkpoints/`), or none.
      operationId: resumeJob
      responses:
        '202':
          description: Queued again
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Transition'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/metrics:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: Metric rows in the order they were written
      description: |
        Page with `after_id` (the `next_after_id` of the previous page; for CSV the
        `X-Next-After-Id` header). `since_step` keeps rows with step > since_step.
      operationId: getMetrics
      parameters:
        - {name: name, in: query, schema: {type: string}}
        - {name: since_step, in: query, schema: {type: integer}}
        - {name: after_id, in: query, schema: {type: integer, minimum: 0}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 100000, default: 10000}}
        - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
      responses:
        '200':
          description: Metric rows
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MetricPage'}
            text/csv:
              schema: {type: string, description: 'step,name,value,wall_time'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/events:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: The job's events as server-sent events
      description: |
        Each event: `id:` the store row id, `event:` metric | progress | state | snapshot |
        artifact | log, `data:` one JSON line (see Event). Reconnect with `Last-Event-ID` (or
        `?last_event_id=`) to continue after that id without missing any. A `:` comment line
        is sent every 15 s when nothing else was. The stream ends once the job is finished and
        every event was sent. At most `--max-streams` (default 32) streams at once; beyond that
        503 with Retry-After.
      operationId: streamEvents
      parameters:
        - {name: Last-Event-ID, in: header, schema: {type: integer, minimum: 0}}
        - {name: last_event_id, in: query, schema: {type: integer, minimum: 0}}
        - name: types
          in: query
          description: comma-separated event types to send (default all)
          schema: {type: string, example: 'state,progress'}
      responses:
        '200':
          description: An event stream
          content:
            text/event-stream:
              schema: {type: string}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/log:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: The job process's log (its stdout, stderr and log lines)
      operationId: getLog
      parameters:
        - {name: tail, in: query, description: only the last N lines, schema: {type: integer, minimum: 1, maximum: 100000}}
        - {name: offset, in: query, description: bytes from this offset (at most 4 MiB), schema: {type: integer, minimum: 0}}
      responses:
        '200':
          description: Log text; X-Log-Size gives the file's size
          headers:
            X-Log-Size: {schema: {type: integer}}
          content:
            text/plain:
              schema: {type: string}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/artifacts:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: Files under the job's artifacts/ directory
      operationId: listArtifacts
      responses:
        '200':
          description: The files (announced = registered by the engine)
          content:
            application/json:
              schema:
                type: object
                properties:
                  job_id: {type: integer}
                  artifacts:
                    type: array
                    items: {$ref: '#/components/schemas/Artifact'}
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/artifacts/{path}:
    parameters:
      - $ref: '#/components/parameters/JobId'
      - name: path
        in: path
        required: true
        description: relative to artifacts/; may contain slashes; no "..", no absolute paths
        schema: {type: string}
    get:
      summary: One artifact file (byte ranges supported)
      operationId: getArtifact
      responses:
        '200':
          description: The file, typed by its extension
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '416': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/snapshots:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: The job's snapshots (clouds, frames, plots), newest first
      operationId: listSnapshots
      parameters:
        - {name: kind, in: query, schema: {type: string, enum: [cloud, frame, plot]}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 100}}
      responses:
        '200':
          description: Snapshot metadata
          content:
            application/json:
              schema:
                type: object
                properties:
                  job_id: {type: integer}
                  snapshots:
                    type: array
                    items: {$ref: '#/components/schemas/Snapshot'}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/clouds/{sid}:
    parameters:
      - $ref: '#/components/parameters/JobId'
      - name: sid
        in: path
        required: true
        description: a snapshot id, or "latest" (optionally with ?name=)
        schema: {type: string}
    get:
      summary: A point-cloud snapshot, binary
      description: |
        RCLD layout (little-endian): "RCLD", u32 version = 1, u32 count, u32 stride = 3,
        u32 groups, groups x u32 sizes, count x 3 float32 xyz, count x 3 uint8 rgb.
        `?format=ply` converts to binary PLY (all groups in one cloud).
      operationId: getCloud
      parameters:
        - {name: format, in: query, schema: {type: string, enum: [rcld, ply], default: rcld}}
        - {name: name, in: query, description: with sid=latest, schema: {type: string}}
      responses:
        '200':
          description: The cloud; X-Snapshot-Id / -Step / -Name describe it
          content:
            application/x-reorient-cloud:
              schema: {type: string, format: binary}
            application/x-ply:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/frames/latest:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      summary: The newest rendered frame (PNG or JPEG)
      operationId: getLatestFrame
      parameters:
        - {name: name, in: query, schema: {type: string}}
        - {name: If-None-Match, in: header, description: the ETag of a frame already shown, schema: {type: string}}
      responses:
        '200':
          description: The frame; ETag is its snapshot id
          headers:
            ETag: {schema: {type: string}, description: 'the snapshot id, quoted ("42")'}
            X-Snapshot-Id: {schema: {type: integer}}
            X-Snapshot-Step: {schema: {type: integer}, description: the step the frame shows}
            X-Snapshot-Name: {schema: {type: string}}
          content:
            image/png:
              schema: {type: string, format: binary}
            image/jpeg:
              schema: {type: string, format: binary}
        '304':
          description: Still the same frame
        '404': {$ref: '#/components/responses/Problem'}
  /api/jobs/{id}/controls:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      summary: Steer a live session (sim.interactive) with a control
      description: |
        The body is one control (see Control). It is queued for the session's next tick; the
        answer gives its id, and the session's `control_applied` metric (step = the tick at
        which it was applied, value = the id) tells when it was applied. Only the holder of
        the job's control token (the submission's `control_token`) may send controls, in
        `X-Control-Token` (besides the server's bearer token when it has one). Unknown fields,
        set_goal with none or several of quaternion | axis + angle | random, a quaternion whose
        norm is outside [0.5, 2] or not finite, a zero axis and values out of range are 422,
        `field` naming the member (as an invalid job spec); a body that is not JSON is 400.
        `step` pauses the session and takes that many steps. A job whose kind takes no
        controls, or that already ended, is 409.
      operationId: sendControl
      parameters:
        - name: X-Control-Token
          in: header
          required: true
          description: the job's control token (missing 401, wrong 403)
          schema: {type: string, example: 0f3c9a1b5d7e2f4a6b8c0d1e2f3a4b5c}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Control'}
      responses:
        '202':
          description: Queued for the session's next tick
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ControlAccepted'}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
        '403': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
  /:
    get:
      summary: The dashboard (web/dist/index.html, or a small embedded page when not built)
      operationId: getDashboard
      security: []
      responses:
        '200':
          description: HTML
          content:
            text/html:
              schema: {type: string}
  /assets/{path}:
    get:
      summary: The dashboard's built assets (web/dist/assets)
      operationId: getDashboardAsset
      security: []
      parameters:
        - {name: path, in: path, required: true, schema: {type: string}}
      responses:
        '200':
          description: A script, style sheet, font or image
        '404': {$ref: '#/components/responses/Problem'}
  /{file}:
    get:
      summary: Other top-level files of web/dist (favicon.ico, ...)
      operationId: getDashboardFile
      security: []
      parameters:
        - {name: file, in: path, required: true, description: one name with an extension, schema: {type: string}}
      responses:
        '200':
          description: The file
        '404': {$ref: '#/components/responses/Problem'}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    JobId:
      name: id
      in: path
      required: true
      description: a positive decimal integer
      schema: {type: integer, minimum: 1}
  responses:
    Problem:
      description: An error
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail]
      properties:
        type: {type: string, example: 'urn:reorient:problem:unprocessable-content'}
        title: {type: string, example: Unprocessable Content}
        status: {type: integer, example: 422}
        detail: {type: string, example: 'config.num_points: must be >= 1, got -1'}
        field: {type: string, example: config.num_points}
        errors:
          type: array
          description: every problem of an invalid spec (422), in field order
          items:
            type: object
            required: [field, detail]
            properties:
              field: {type: string, example: config.num_points}
              detail: {type: string, example: 'must be >= 1, got -1'}
    State:
      type: string
      enum: [queued, running, succeeded, failed, cancelled, interrupted]
    Spec:
      type: object
      required: [kind]
      additionalProperties: false
      properties:
        kind: {type: string, example: assets.sample}
        name: {type: string, maxLength: 200}
        config: {type: object, description: 'the kind''s config (GET /api/kinds); defaults fill the rest'}
        limits:
          type: object
          additionalProperties: false
          description: 'what this job may use, each at most the server''s maximum (reorient serve --job-wall, --job-memory, --job-disk; above it: 422); 0 or absent = the server''s'
          properties:
            wall_s: {type: number, minimum: 0}
            memory_mb: {type: integer, minimum: 0}
            disk_mb: {type: integer, minimum: 0}
    Created:
      type: object
      properties:
        id: {type: integer}
        state: {$ref: '#/components/schemas/State'}
        url: {type: string}
        created: {type: boolean, description: false when an Idempotency-Key matched}
        control_token:
          type: string
          pattern: '^[0-9a-f]{32}$'
          description: 'a kind that takes controls (sim.interactive): the token of POST /api/jobs/{id}/controls, given only here'
    Transition:
      type: object
      properties:
        id: {type: integer}
        state: {$ref: '#/components/schemas/State'}
        cancel_requested: {type: boolean}
        grace_s: {type: number}
        attempt: {type: integer}
        resume_from: {type: string, nullable: true}
    Progress:
      type: object
      properties:
        fraction: {type: number, minimum: 0, maximum: 1}
        message: {type: string}
        eta_s: {type: number, nullable: true}
    Job:
      type: object
      properties:
        id: {type: integer}
        kind: {type: string}
        name: {type: string}
        state: {$ref: '#/components/schemas/State'}
        created_at: {type: number, description: seconds since the Unix epoch}
        queued_at: {type: number}
        started_at: {type: number, nullable: true}
        finished_at: {type: number, nullable: true}
        progress: {$ref: '#/components/schemas/Progress'}
        attempt: {type: integer, description: 0 for the first run, +1 per resume}
        pid: {type: integer, nullable: true}
        exit_status: {type: integer, nullable: true}
        signal: {type: integer, nullable: true, description: the signal that ended the process}
        error: {type: string, nullable: true}
        log_tail: {type: string, nullable: true, description: last lines of the log of a failed job}
        cancel_requested: {type: boolean}
        resume_from: {type: string, nullable: true}
        checkpoint: {type: string, nullable: true, description: newest announced checkpoint}
        summary: {type: object, description: summary.json of the run}
        spec: {$ref: '#/components/schemas/Spec'}
    JobDetail:
      allOf:
        - $ref: '#/components/schemas/Job'
        - type: object
          properties:
            metrics:
              type: array
              items:
                type: object
                properties:
                  name: {type: string}
                  count: {type: integer}
                  last_step: {type: integer}
                  last_value: {type: number}
    JobList:
      type: object
      properties:
        jobs:
          type: array
          items: {$ref: '#/components/schemas/Job'}
        total: {type: integer}
        limit: {type: integer}
        offset: {type: integer}
    Metric:
      type: object
      properties:
        id: {type: integer}
        step: {type: integer}
        name: {type: string}
        value: {type: number}
        wall_time: {type: number}
    MetricPage:
      type: object
      properties:
        job_id: {type: integer}
        metrics:
          type: array
          items: {$ref: '#/components/schemas/Metric'}
        next_after_id: {type: integer, nullable: true}
    Event:
      description: |
        data of each event type: metric {step, name, value, wall_time}; progress {fraction,
        message, eta_s, time}; state {state, attempt?, error?, exit_status?, signal?,
        cancel_requested?, resume_from?, time}; snapshot (a Snapshot + time); artifact {path,
        size, time}; log {line, time}.
      type: object
    Control:
      description: |
        One control of a live session; `action` tells which. set_goal takes exactly one of
        quaternion [w, x, y, z] (world frame; normalised), axis [x, y, z] (world frame;
        normalised) + angle (rad), or random (a goal from the task's distribution); with
        `relative` true the rotation is applied to the object's current orientation. reset
        starts a new episode (the goal kept); step takes 1..600 steps while paused; speed sets
        the real-time factor; view the viewer's camera.
      oneOf:
        - $ref: '#/components/schemas/SetGoalQuaternion'
        - $ref: '#/components/schemas/SetGoalAxisAngle'
        - $ref: '#/components/schemas/SetGoalRandom'
        - $ref: '#/components/schemas/SessionAction'
        - $ref: '#/components/schemas/StepControl'
        - $ref: '#/components/schemas/SpeedControl'
        - $ref: '#/components/schemas/ViewControl'
    SetGoalQuaternion:
      type: object
      required: [action, quaternion]
      additionalProperties: false
      properties:
        action: {type: string, enum: [set_goal]}
        quaternion:
          type: array
          items: {type: number}
          minItems: 4
          maxItems: 4
          description: '[w, x, y, z], norm in [0.5, 2]'
          example: [0.988771, 0, 0, 0.149438]
        relative: {type: boolean, default: false}
    SetGoalAxisAngle:
      type: object
      required: [action, axis, angle]
      additionalProperties: false
      properties:
        action: {type: string, enum: [set_goal]}
        axis:
          type: array
          items: {type: number}
          minItems: 3
          maxItems: 3
          description: '[x, y, z], not zero'
          example: [0, 0, 1]
        angle: {type: number, description: radians, example: 0.3}
        relative: {type: boolean, default: false}
    SetGoalRandom:
      type: object
      required: [action, random]
      additionalProperties: false
      properties:
        action: {type: string, enum: [set_goal]}
        random: {type: boolean, enum: [true]}
        relative: {type: boolean, default: false}
    SessionAction:
      type: object
      required: [action]
      additionalProperties: false
      properties:
        action: {type: string, enum: [reset, pause, resume]}
    StepControl:
      type: object
      required: [action, steps]
      additionalProperties: false
      properties:
        action: {type: string, enum: [step]}
        steps: {type: integer, minimum: 1, maximum: 600}
    SpeedControl:
      type: object
      required: [action, factor]
      additionalProperties: false
      properties:
        action: {type: string, enum: [speed]}
        factor: {type: number, minimum: 0.05, maximum: 8}
    ViewControl:
      type: object
      required: [action, name]
      additionalProperties: false
      properties:
        action: {type: string, enum: [view]}
        name: {type: string, enum: [oblique, front, side, top]}
    ControlAccepted:
      type: object
      description: '`control`: the body, normalised (the quaternion and the axis unit, `relative` of set_goal filled in)'
      required: [control_id, job_id, control]
      properties:
        control_id: {type: integer, description: 'the value of the control_applied metric once applied'}
        job_id: {type: integer}
        control: {$ref: '#/components/schemas/Control'}
    Artifact:
      type: object
      properties:
        path: {type: string}
        size: {type: integer}
        announced: {type: boolean}
        content_type: {type: string}
        url: {type: string}
    Snapshot:
      type: object
      properties:
        sid: {type: integer}
        kind: {type: string, enum: [cloud, frame, plot]}
        name: {type: string}
        step: {type: integer}
        mime: {type: string}
        size: {type: integer}
        time: {type: number}
        url: {type: string}
    Kind:
      type: object
      properties:
        kind: {type: string}
        description: {type: string}
        schema: {type: object, description: JSON schema of the config}
        defaults: {type: object}
    Health:
      type: object
      properties:
        status: {type: string, example: ok}
        version: {type: string}
        scheduler:
          type: object
          properties:
            max_jobs: {type: integer}
            running: {type: integer}
            reattached: {type: integer}
        streams:
          type: object
          properties:
            active: {type: integer}
            max: {type: integer}
    Version:
      type: object
      properties:
        name: {type: string}
        version: {type: string}
        torch: {type: string}
        build_type: {type: string}
        compiler: {type: string}
