-- load.lua — wrk script for tests/bench/load.sh and soak.sh: a mix of cached hits, interpolations and
-- misses against POST /v1/predict (and a few map GETs), counting answers by status per thread.
-- Environment: PD_MIX="hit,interp,miss,map" percentages (default 70,15,10,5); PD_MISS_KEYS = number of
-- distinct miss points (0 = unbounded: every miss a new point).
local mix = {70, 15, 10, 5}
local miss_keys = tonumber(os.getenv("PD_MISS_KEYS") or "0")
do
  local s = os.getenv("PD_MIX")
  if s then
    local i = 1
    for v in string.gmatch(s, "%d+") do mix[i] = tonumber(v); i = i + 1 end
  end
end
local hdr = {["Content-Type"] = "application/json"}
-- the seeded map (load.sh): velocity 300, densities 4/6/8 g/cm3, diameters 20/30/40 um
local dens = {4, 6, 8}
local dias = {20, 30, 40}
local threads = {}
local counter = 0

function setup(thread)
  counter = counter + 1
  thread:set("id", counter)
  table.insert(threads, thread)
end

function init(args)
  statuses = {}
  math.randomseed(os.time() + id * 7919)
  n_miss = 0
end

local function q(rho, d, mode)
  return string.format('{"substrate":"pa6","particle":{"density_g_cm3":%.2f},"diameter_um":%.1f,' ..
                       '"velocity_m_s":300,"mode":"%s","wait_s":0}', rho, d, mode)
end

function request()
  local r = math.random(100)
  if r <= mix[1] then
    return wrk.format("POST", "/v1/predict", hdr, q(dens[math.random(3)], dias[math.random(3)], "cached"))
  elseif r <= mix[1] + mix[2] then
    return wrk.format("POST", "/v1/predict", hdr, q(4 + 4 * math.random(), 20 + 20 * math.random(), "auto"))
  elseif r <= mix[1] + mix[2] + mix[3] then
    local k
    if miss_keys > 0 then k = math.random(miss_keys) else n_miss = n_miss + 1; k = id * 1000000 + n_miss end
    -- off the map (310-400 m/s), distinct per k
    local v = 310 + (k % 90)
    local rho = 3 + (math.floor(k / 90) % 700) / 100
    local body = string.format('{"substrate":"pa6","particle":{"density_g_cm3":%.2f},"diameter_um":%.1f,' ..
                               '"velocity_m_s":%d,"mode":"exact","wait_s":0}', rho, 10 + (math.floor(k / 63000) % 400) / 10, v)
    return wrk.format("POST", "/v1/predict", hdr, body)
  else
    return wrk.format("GET", "/v1/maps/pa6?velocity_m_s=300&format=json")
  end
end

function response(status, headers, body)
  statuses[status] = (statuses[status] or 0) + 1
end

function done(summary, latency, requests)
  local total = {}
  for _, t in ipairs(threads) do
    local s = t:get("statuses")
    for k, v in pairs(s) do total[k] = (total[k] or 0) + v end
  end
  local parts = {}
  for k, v in pairs(total) do table.insert(parts, k .. "=" .. v) end
  table.sort(parts)
  local e = summary.errors
  io.write(string.format("RESULT requests=%d duration_s=%.1f rps=%.0f p50_ms=%.2f p90_ms=%.2f p99_ms=%.2f " ..
                         "max_ms=%.1f connect_err=%d read_err=%d write_err=%d timeouts=%d statuses=%s\n",
                         summary.requests, summary.duration / 1e6, summary.requests / (summary.duration / 1e6),
                         latency:percentile(50) / 1e3, latency:percentile(90) / 1e3, latency:percentile(99) / 1e3,
                         latency.max / 1e3, e.connect, e.read, e.write, e.timeout, table.concat(parts, ",")))
end
