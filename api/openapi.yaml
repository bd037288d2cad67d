openapi: 3.0.3
info:
  title: terrain-lod
  version: 0.1.0
  description: |
    Terrain simplification as a service: upload a terrain file, follow its build job, then serve
    Cesium quantized-mesh tiles, meshes refined on demand inside a bounding box, and persistent
    refinements.

    Conventions:
    - Ids (terrains, jobs, refinements) are 32 lowercase hex digits (128 random bits). Any other id
      in a path answers 404 without touching storage, so "..", "%2e%2e" and "/" cannot traverse.
    - Errors are `application/problem+json` (RFC 9457): `type` (`urn:terrain-lod:problem:<slug>`),
      `title`, `status`, `detail` (names the parameter and what is wrong) and, for a bad parameter,
      `parameter`.
    - Writes (POST, DELETE) need `Authorization: Bearer <token>` when the server was started with
      `--token` (401 without it, 403 with a wrong one). Reads are always public.
    - Every response carries CORS headers (`Access-Control-Allow-Origin`, default `*`; `--cors`
      restricts it to a list); OPTIONS on any path is a preflight answered 204.
    - Tiles use the geographic TMS pyramid of CesiumJS (EPSG:4326): level z has 2^(z+1) x 2^z
      tiles, x from -180 degrees eastwards, y from -90 degrees northwards.
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    TerrainId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: '^[0-9a-f]{32}$'}
    JobId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: '^[0-9a-f]{32}$'}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail]
      properties:
        type: {type: string, example: 'urn:terrain-lod:problem:invalid-parameter'}
        title: {type: string, example: Invalid request parameter}
        status: {type: integer, example: 400}
        detail: {type: string, example: 'bbox [w,s,e,n]: west must be less than east'}
        parameter: {type: string, example: bbox}
    Bbox:
      type: array
      description: WGS84 degrees [west, south, east, north]; |lon| <= 180, |lat| <= 90, w < e, s < n.
      minItems: 4
      maxItems: 4
      items: {type: number}
    Accepted:
      type: object
      properties:
        id: {type: string, description: terrain id}
        job: {type: string, example: /v1/jobs/0123456789abcdef0123456789abcdef}
        terrain: {type: string, example: /v1/terrains/0123456789abcdef0123456789abcdef}
    Job:
      type: object
      properties:
        id: {type: string}
        terrain_id: {type: string}
        terrain: {type: string}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        stage: {type: string, enum: ['', ingest, triangulate, simplify, anneal, tile]}
        progress: {type: number, minimum: 0, maximum: 1, description: over the whole build}
        queued_at: {type: string, format: date-time, nullable: true}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        stage_seconds: {type: object, additionalProperties: {type: number}, description: seconds per finished stage}
        attempts: {type: integer, description: runs interrupted by a server restart (the build is re-run up to 3 times)}
        error: {type: string, nullable: true, description: why the job failed (names the file and the problem)}
        cancel_requested: {type: boolean, description: only in the answer to DELETE of a running job}
    Terrain:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        state: {type: string, enum: [queued, building, ready, failed, cancelled]}
        format: {type: string}
        crs: {type: string, description: source CRS (resolved by the build once ready)}
        created_at: {type: string, format: date-time}
        updated_at: {type: string, format: date-time}
        built_at: {type: string, format: date-time}
        version: {type: integer, description: 1 when built, +1 per refinement added or removed; 0 before}
        job: {type: string}
        options: {type: object, description: the build options as given (with defaults filled)}
        upload_bytes: {type: integer}
        bounds: {$ref: '#/components/schemas/Bbox'}
        counts:
          type: object
          properties:
            input_points: {type: integer}
            vertices: {type: integer}
            triangles: {type: integer}
        levels:
          type: object
          properties:
            min_zoom: {type: integer}
            max_zoom: {type: integer}
        measured_error: {type: number, description: metres, measured error of the deepest served level}
        target_error: {type: number}
        layer: {type: string, example: /v1/terrains/0123456789abcdef0123456789abcdef/layer.json}
        tiles: {type: string}
        refinements: {type: integer}
        error: {type: string}
    Refinement:
      type: object
      properties:
        id: {type: string}
        bbox: {$ref: '#/components/schemas/Bbox'}
        max_error: {type: number}
        created_at: {type: string, format: date-time}
        version: {type: integer, description: terrain version after it (POST answer only)}
        seconds: {type: number, description: time taken (POST answer only)}
  responses:
    BadRequest:
      description: a parameter or the body is invalid (the problem names which and why)
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    NotFound:
      description: no such object (or an id that is not 32 lowercase hex digits), or a tile outside the pyramid or not built
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    NotReady:
      description: the terrain exists but is not built (state queued, building, failed or cancelled)
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unauthorized:
      description: a write without `Authorization` while the server requires a token
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Forbidden:
      description: a write with a wrong bearer token
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unavailable:
      description: the build pipeline is not wired into this binary (type pipeline-not-wired), the build queue is full, or the server is stopping
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
paths:
  /v1/terrains:
    post:
      summary: Upload a terrain file and start its build
      description: |
        The request body is the file itself (`curl --data-binary @file`), streamed to disk. Checked
        before anything is stored: the query, the CRS (must exist in the PROJ database), an empty
        body, the body size, and cheap signatures (LAS header: signature, version, sizes, declared
        points against the file length; LAZ is refused with 415; PLY/PCD headers; XYZ needs a line of
        three numbers; no NUL bytes in text formats). Subtler problems fail the build job with a message.
        The upload is fsynced before the 202, so an accepted upload survives a crash.
      security: [{}, {bearer: []}]
      parameters:
        - {name: format, in: query, required: true, schema: {type: string, enum: [las, pcd, ply, xyz, raster]},
           description: 'raster = anything GDAL reads (GeoTIFF, ESRI ASCII grid, SRTM .hgt, netCDF...)'}
        - {name: name, in: query, schema: {type: string, maxLength: 200, default: ''}}
        - {name: crs, in: query, schema: {type: string, pattern: '^EPSG:[0-9]+(\+[0-9]+)?$'},
           description: 'source CRS, EPSG:H or EPSG:H+V (compound with a vertical CRS). Default: the one the file states. Required for xyz.'}
        - {name: target_error, in: query, schema: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 1000000, default: 1.0},
           description: 'metres: the finest error the default pyramid serves; refinements go below it, down to 0'}
        - {name: max_zoom, in: query, schema: {type: integer, minimum: 0, maximum: 24},
           description: 'deepest tile level; default: chosen by the build from the data resolution'}
        - {name: anneal_seconds, in: query, schema: {type: number, minimum: 0, maximum: 3600, default: 2.0},
           description: 'seconds of simulated annealing, shared by the tile levels (each an equal share of what is left; levels too coarse to move pass theirs on); 0 disables it.
             Each level''s greedy cut (at its vertical error) is annealed at its triangle count and kept
             when that lowers its max vertical error at the posts; the job''s levels list greedy_error_m
             beside measured_error_m and annealed. Finer levels are cut from the annealed coarser ones.'}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, format: binary}
      responses:
        '202':
          description: accepted; poll the job
          headers:
            Location: {schema: {type: string}, description: '/v1/terrains/{id}'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Accepted'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '413':
          description: the body is larger than `--max-upload` (default 512 MiB)
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '415':
          description: a LAZ (compressed LAS) body
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      summary: List terrains (every state), oldest first
      responses:
        '200':
          description: the terrains
          content:
            application/json:
              schema:
                type: object
                properties:
                  terrains: {type: array, items: {$ref: '#/components/schemas/Terrain'}}
  /v1/terrains/{id}:
    parameters: [{$ref: '#/components/parameters/TerrainId'}]
    get:
      summary: One terrain; bounds, CRS, counts, levels, version and measured error once ready
      responses:
        '200':
          description: the terrain
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Terrain'}
        '404': {$ref: '#/components/responses/NotFound'}
    delete:
      summary: Delete a terrain (cancels its build if running), its tiles and its upload
      security: [{}, {bearer: []}]
      responses:
        '204': {description: deleted}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/terrains/{id}/layer.json:
    parameters: [{$ref: '#/components/parameters/TerrainId'}]
    get:
      summary: Cesium layer.json of a ready terrain
      description: |
        As the build (and the latest refinement) wrote it, with `version` set to "1.0.<terrain
        version>" and `tiles` set to ["{z}/{x}/{y}.terrain?v={version}"], so a refinement changes the
        tile URLs and caches fetch the new tiles. `Cache-Control: no-cache`, ETag, If-None-Match -> 304.
      responses:
        '200':
          description: layer.json
          headers:
            ETag: {schema: {type: string}}
          content:
            application/json:
              schema: {type: object}
        '304': {description: not modified}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/NotReady'}
  /v1/terrains/{id}/{z}/{x}/{y}.terrain:
    parameters:
      - {$ref: '#/components/parameters/TerrainId'}
      - {name: z, in: path, required: true, schema: {type: integer, minimum: 0, maximum: 24}}
      - {name: x, in: path, required: true, schema: {type: integer, minimum: 0}, description: '< 2^(z+1)'}
      - {name: y, in: path, required: true, schema: {type: integer, minimum: 0}, description: '< 2^z, from the south'}
      - {name: v, in: query, schema: {type: string}, description: 'the layer.json version; when it is the current one the tile is cacheable for a day (immutable), else no-cache'}
      - {name: Accept, in: header, schema: {type: string},
         description: 'as CesiumJS sends it, e.g. application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata'}
    get:
      summary: One quantized-mesh-1.0 tile
      description: |
        The stored gzip bytes with `Content-Encoding: gzip` (plain bytes to a client whose
        Accept-Encoding lacks gzip), `Content-Type: application/vnd.quantized-mesh`, a strong ETag
        (If-None-Match -> 304), Cache-Control, CORS. Extensions are negotiated from Accept.
      responses:
        '200':
          description: the tile
          headers:
            ETag: {schema: {type: string}}
            Content-Encoding: {schema: {type: string, enum: [gzip]}}
            Cache-Control: {schema: {type: string}}
          content:
            application/vnd.quantized-mesh:
              schema: {type: string, format: binary}
        '304': {description: not modified}
        '400': {$ref: '#/components/responses/BadRequest'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/NotReady'}
  /v1/terrains/{id}/mesh:
    parameters: [{$ref: '#/components/parameters/TerrainId'}]
    get:
      summary: The mesh inside a box, refined on demand to max_error
      description: |
        Expands collapse trees only inside the box. JSON: `vertices` as [lon, lat, height],
        `triangles` as index triples, `max_error` measured. PLY: binary, in the terrain's local
        east-north-up frame (metres). At max_error 0 every original point inside the box is a vertex
        with its original height.
      parameters:
        - {name: bbox, in: query, required: true, schema: {type: string, example: '-105.50,37.55,-105.48,37.57'},
           description: 'w,s,e,n in WGS84 degrees; must meet the terrain bounds (else 400 bbox-outside-terrain)'}
        - {name: max_error, in: query, required: true, schema: {type: number, minimum: 0}, description: metres}
        - {name: format, in: query, schema: {type: string, enum: [json, ply], default: json}}
      responses:
        '200':
          description: the mesh
          content:
            application/json:
              schema:
                type: object
                properties:
                  vertices: {type: array, items: {type: array, items: {type: number}, minItems: 3, maxItems: 3}}
                  triangles: {type: array, items: {type: array, items: {type: integer}, minItems: 3, maxItems: 3}}
                  max_error: {type: number}
            application/octet-stream:
              schema: {type: string, format: binary}
        '400': {$ref: '#/components/responses/BadRequest'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/NotReady'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /v1/terrains/{id}/refinements:
    parameters: [{$ref: '#/components/parameters/TerrainId'}]
    post:
      summary: Refine the served terrain inside a box below the build's target_error
      description: |
        Deeper levels become available inside the box (layer.json `available` grows), tiles touching
        the box are re-cut, all other tiles stay byte-identical, and the terrain version (and
        layer.json `version`) changes. Synchronous: answers when the new tiles are served.
      security: [{}, {bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [bbox, max_error]
              additionalProperties: false
              properties:
                bbox: {$ref: '#/components/schemas/Bbox'}
                max_error: {type: number, minimum: 0, description: 'metres, below the build target_error; 0 = full resolution'}
      responses:
        '201':
          description: applied
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Refinement'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/NotReady'}
        '413': {description: body over 1 MiB}
        '503': {$ref: '#/components/responses/Unavailable'}
    get:
      summary: The refinements applied, oldest first
      responses:
        '200':
          description: refinements and the current version
          content:
            application/json:
              schema:
                type: object
                properties:
                  refinements: {type: array, items: {$ref: '#/components/schemas/Refinement'}}
                  version: {type: integer}
        '404': {$ref: '#/components/responses/NotFound'}
  /v1/terrains/{id}/refinements/{rid}:
    parameters:
      - {$ref: '#/components/parameters/TerrainId'}
      - {name: rid, in: path, required: true, schema: {type: string, pattern: '^[0-9a-f]{32}$'}}
    delete:
      summary: Undo one refinement (later ones are re-cut without it); the version changes
      security: [{}, {bearer: []}]
      responses:
        '200':
          description: removed
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: string}
                  deleted: {type: boolean}
                  version: {type: integer}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {$ref: '#/components/responses/NotReady'}
  /v1/jobs/{id}:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: A build job
      responses:
        '200':
          description: the job
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '404': {$ref: '#/components/responses/NotFound'}
    delete:
      summary: Cancel a build job
      description: A queued job is cancelled at once; a running one stops at its next check (state stays running with cancel_requested until then).
      security: [{}, {bearer: []}]
      responses:
        '200':
          description: the job after the request
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '403': {$ref: '#/components/responses/Forbidden'}
        '404': {$ref: '#/components/responses/NotFound'}
        '409': {description: the job already finished (done or failed)}
  /healthz:
    get:
      summary: Liveness
      responses:
        '200':
          description: '{"status":"ok"}'
  /readyz:
    get:
      summary: Readiness
      responses:
        '200':
          description: '{"ready":true,"pipeline":bool,"data_dir":...}'
        '503':
          description: '{"ready":false,"reason":"shutting down" | "data dir not writable"}'
  /metrics:
    get:
      summary: Prometheus text exposition
      description: |
        terrain_http_requests_total{route,method,status}, terrain_http_request_duration_seconds
        (histogram per route), terrain_http_response_bytes_total, terrain_tiles_served_total,
        terrain_tile_bytes_served_total, terrain_tile_cache_requests_total{result},
        terrain_tile_cache_bytes, terrain_jobs{state}, terrain_terrains{state}.
      responses:
        '200':
          description: text/plain; version=0.0.4
