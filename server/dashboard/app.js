// The chuted dashboard: the job and campaign lists (#/), a job's page (#/jobs/ID) with its
// profiles, and a campaign's page (#/campaigns/ID) with its members, fits and figures.
// Plain browser JavaScript, uPlot for the charts; everything comes from the /v1 API.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  let token = sessionStorage.getItem("chute-token") || "";
  let view = null; // the open view: {stop()}

  // ---- API access (the token, when the server has one, goes in the Authorization header)

  class ApiError extends Error {}

  function headers(extra) {
    return Object.assign(token ? { Authorization: "Bearer " + token } : {}, extra || {});
  }

  function askToken() {
    $("token-form").hidden = false;
    $("token").focus();
  }

  async function api(path, raw) {
    const r = await fetch(path, { headers: headers() });
    if (r.status === 401) {
      askToken();
      throw new ApiError("this server needs its token (enter it above)");
    }
    if (raw && r.ok) return r.blob();
    const body = await r.json();
    if (!r.ok) throw new ApiError(`${path}: ${(body.error && body.error.message) || r.status}`);
    return body;
  }

  // Reads a server-sent event stream with fetch (an EventSource cannot send the token);
  // calls onMessage({event, id, data}) for each message until the stream ends.
  async function readStream(path, lastId, signal, onMessage) {
    const extra = lastId ? { "Last-Event-ID": String(lastId) } : {};
    const r = await fetch(path, { headers: headers(extra), signal });
    if (!r.ok) throw new ApiError(`${path}: HTTP ${r.status}`);
    const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buf += value;
      let end;
      while ((end = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, end);
        buf = buf.slice(end + 2);
        const msg = { event: "message", id: null, data: "" };
        for (const line of block.split("\n")) {
          if (line === "" || line.startsWith(":")) continue;
          const c = line.indexOf(":");
          const field = c < 0 ? line : line.slice(0, c);
          const v = c < 0 ? "" : line.slice(c + 1).replace(/^ /, "");
          if (field === "data") msg.data += (msg.data ? "\n" : "") + v;
          else if (field === "event") msg.event = v;
          else if (field === "id") msg.id = v;
        }
        if (msg.data) onMessage(msg);
      }
    }
  }

  // At most one refresh in flight, and one more queued behind it: returns the scheduler.
  function serialized(refresh, signal) {
    let pending = null;
    const schedule = () => {
      if (pending) { pending.again = true; return; }
      pending = { again: false };
      refresh().catch(showError).finally(() => {
        const again = pending.again;
        pending = null;
        if (again && !signal.aborted) schedule();
      });
    };
    return schedule;
  }

  // Follows an event stream until its `end`, resuming a dropped connection after the last
  // event seen (Last-Event-ID); onMessage(m) for every message, `end` included.
  async function follow(path, lastId, signal, onMessage) {
    while (!signal.aborted) {
      let ended = false;
      try {
        await readStream(path, lastId, signal, (m) => {
          if (m.event === "end") ended = true;
          else if (m.id) lastId = m.id;
          onMessage(m);
        });
      } catch (e) {
        if (signal.aborted) return;
        showError(e);
      }
      if (ended) return;
      await new Promise((r) => setTimeout(r, 1000)); // dropped: resume after the last event seen
    }
  }

  function showError(e) {
    $("error").textContent = e ? (e instanceof ApiError ? e.message : `error: ${e.message || e}`) : "";
  }

  // ---- formatting

  const num = (x, digits = 3) => (x === null || x === undefined ? "–" : typeof x === "number" ? x.toPrecision(digits) : String(x));
  const fixed = (x, digits = 2) => (x === null || x === undefined ? "–" : Number(x).toFixed(digits));

  function statusCell(el, status) {
    el.textContent = status;
    el.className = "status-" + status;
  }

  function timeOf(p) {
    if (!p) return "–";
    if (p.t_target === null || p.t_target === undefined) return `${fixed(p.t)} (end not known yet)`;
    return `${fixed(p.t)} of ${fixed(p.t_target)}`;
  }

  async function showHealth() {
    const h = await api("/v1/health");
    $("health").textContent = `version ${h.version} · workers ${h.busy_workers}/${h.workers} busy · ${h.queued} queued`;
  }

  // ---- the job list

  // A row of a list: a cell per field (in order, each marked with its field's name), the
  // first a link to `href`.
  function listRow(href, fields) {
    const tr = document.createElement("tr");
    Object.entries(fields).forEach(([field, text], i) => {
      const td = document.createElement("td");
      if (i === 0) {
        const a = document.createElement("a");
        a.href = href;
        a.textContent = text;
        td.append(a);
      } else td.textContent = text;
      td.dataset.field = field;
      tr.append(td);
    });
    return tr;
  }

  function jobsView() {
    let timer = null;
    let stopped = false;
    async function refresh() {
      try {
        const [list, campaigns] = await Promise.all([api("/v1/jobs?limit=100"), api("/v1/campaigns"), showHealth()]);
        if (stopped) return;
        renderCampaigns(campaigns);
        const body = $("jobs").tBodies[0];
        body.replaceChildren(
          ...list.jobs.map((j) => {
            const tr = listRow(`#/jobs/${j.id}`, {
              id: j.id, name: j.name || "", status: j.status, phase: j.phase || "",
              progress: j.progress && j.progress.fraction !== null ? `${(100 * j.progress.fraction).toFixed(0)} %` : "–",
              t: timeOf(j.progress), submitted: j.timestamps.submitted,
            });
            tr.dataset.job = j.id;
            statusCell(tr.cells[2], j.status);
            return tr;
          }));
        $("jobs-total").textContent = `${list.total} job${list.total === 1 ? "" : "s"}`;
        showError(null);
      } catch (e) {
        showError(e);
      }
      if (!stopped) timer = setTimeout(refresh, 2000);
    }
    function renderCampaigns(list) {
      $("campaigns-table").tBodies[0].replaceChildren(...list.campaigns.map((c) => {
        const tr = listRow(`#/campaigns/${c.id}`, {
          id: c.id, name: c.name, state: c.state, members: String(c.members), finished: String(c.finished),
          progress: `${(100 * c.progress).toFixed(0)} %`,
        });
        tr.dataset.campaign = c.id;
        return tr;
      }));
    }
    $("jobs-view").hidden = false;
    refresh();
    return { stop() { stopped = true; clearTimeout(timer); $("jobs-view").hidden = true; } };
  }

  // ---- a job's page

  // The charts: a profile against depth (z when the volume-fraction fit failed), with its fits.
  const CHARTS = [
    { key: "nu", title: "volume fraction ν", unit: "1", series: [["nu", "ν", "#1565c0"], ["nu_fit", "tanh fit", "#ef6c00", true]] },
    { key: "vx", title: "velocity v_x", unit: "√(gd)", series: [["vx", "v_x", "#1565c0"], ["vx_tangent", "tangent at inflection", "#ef6c00", true], ["vx_creep_fit", "creep fit", "#6a1b9a", true]] },
    { key: "T", title: "granular temperature T", unit: "gd", series: [["T", "T", "#1565c0"]] },
    { key: "wy", title: "angular velocity ω_y", unit: "√(g/d)", series: [["wy", "ω_y", "#1565c0"], ["half_shear", "(dv_x/dz)/2", "#ef6c00", true]] },
    { key: "Nc", title: "contacts per grain N_c", unit: "1", series: [["Nc", "N_c", "#1565c0"]] },
  ];

  function chartData(profiles, chart) {
    const byDepth = Array.isArray(profiles.depth) && profiles.depth.every((d) => d !== null);
    const x = byDepth ? profiles.depth : profiles.z;
    const column = (name) => {
      if (name === "half_shear") return (profiles.shear_rate || []).map((g) => (g === null ? null : g / 2));
      return profiles[name] || x.map(() => null);
    };
    const cols = [x, ...chart.series.map(([name]) => column(name))];
    // uPlot wants x ascending: depth falls as z rises, so reverse then
    const order = x.map((_, i) => i);
    if (x.length > 1 && x[0] > x[x.length - 1]) order.reverse();
    return { byDepth, data: cols.map((c) => order.map((i) => c[i])) };
  }

  function jobView(id) {
    const controller = new AbortController();
    const charts = new Map();
    const statuses = [];
    let job = null;
    let profileUpdates = 0;

    function renderJob(j) {
      job = j;
      $("job-id").textContent = j.id;
      $("job-name").textContent = j.name ? `(${j.name})` : "";
      statusCell($("job-status"), j.status);
      if (statuses[statuses.length - 1] !== j.status) statuses.push(j.status);
      $("job-view").dataset.statuses = statuses.join(" ");
      $("job-phase").textContent = j.phase || "–";
      const p = j.progress || {};
      $("job-t").textContent = timeOf(j.progress);
      $("job-step").textContent = p.step ?? "–";
      $("job-rate").textContent = num(p.steps_per_s, 4);
      $("job-eta").textContent = p.eta_s === null || p.eta_s === undefined ? "–" : `${p.eta_s.toFixed(0)} s`;
      $("job-q").textContent = num(p.q_star);
    }

    function renderProfiles(doc) {
      const p = doc.profiles;
      $("profiles-note").textContent = p
        ? `${doc.provisional ? "provisional (running averages)" : "final"} profiles: ${doc.samples} samples`
        : "no profiles yet: the run has not sampled";
      if (p) {
        for (const c of CHARTS) {
          const { byDepth, data } = chartData(p, c);
          let entry = charts.get(c.key);
          if (!entry || entry.byDepth !== byDepth) {
            if (entry) entry.plot.destroy();
            const box = entry ? entry.box : document.createElement("div");
            if (!entry) {
              box.className = "chart";
              box.dataset.chart = c.key;
              box.innerHTML = `<h3>${c.title} [${c.unit}]</h3>`;
              $("charts").append(box);
            }
            const plot = new uPlot({
              width: 420, height: 260,
              scales: { x: { time: false } },
              axes: [{ label: byDepth ? "depth [d]" : "z [d] (no depth: the ν fit failed)" }, { label: c.unit }],
              series: [{ label: byDepth ? "depth" : "z" }, ...c.series.map(([, label, stroke, dashed]) => (
                { label, stroke, width: dashed ? 1.5 : 2, dash: dashed ? [6, 4] : undefined, points: { show: !dashed, size: 4 } }))],
            }, data, box);
            entry = { box, plot, byDepth };
            charts.set(c.key, entry);
          } else {
            entry.plot.setData(data);
          }
          entry.box.dataset.points = String(data[1].filter((v) => v !== null).length);
        }
      }
      profileUpdates += 1;
      $("charts").dataset.updates = String(profileUpdates);
      const body = $("scalars").tBodies[0];
      body.replaceChildren(...Object.entries(doc.scalars || {}).map(([name, s]) => {
        const tr = document.createElement("tr");
        tr.dataset.scalar = name;
        const cells = [name, num(s.value, 4), num(s.uncertainty, 2), s.unit || "", s.reason || s.uncertainty_reason || ""];
        cells.forEach((text, i) => {
          const td = document.createElement("td");
          td.textContent = text;
          if (i === 1 || i === 2) td.className = "num";
          if (i === 1 && s.value !== null) td.dataset.value = String(s.value);
          tr.append(td);
        });
        return tr;
      }));
    }

    async function refresh() {
      const [j] = await Promise.all([api(`/v1/jobs/${id}`), showHealth()]);
      if (controller.signal.aborted) return;
      renderJob(j);
      if (j.result && j.result.available) {
        const doc = await api(`/v1/jobs/${id}/profiles`);
        if (!controller.signal.aborted) renderProfiles(doc);
      } else {
        $("profiles-note").textContent = "no profiles yet";
      }
    }

    const scheduleRefresh = serialized(refresh, controller.signal);

    // the job's event stream: stored events mean new state or profiles (refetched), `live`
    // carries the worker's progress, `end` says the job is final
    const followJob = () => follow(`/v1/jobs/${id}/events?stream=1&live_ms=1000`, job ? job.version : 0, controller.signal,
      (m) => (m.event === "live" ? renderJob(JSON.parse(m.data)) : scheduleRefresh()));

    $("job-view").hidden = false;
    $("charts").replaceChildren();
    $("scalars").tBodies[0].replaceChildren();
    delete $("charts").dataset.updates;
    delete $("job-view").dataset.statuses;
    refresh().then(() => { showError(null); return followJob(); }).catch(showError);
    return {
      stop() {
        controller.abort();
        for (const { plot } of charts.values()) plot.destroy();
        $("job-view").hidden = true;
      },
    };
  }

  // ---- a campaign's page: members by status, the fits, the figures; refreshed at each of
  // its events (the stream ends once the campaign is completed or cancelled)

  const FIGURES = ["phase_diagram", "l_over_W", "h_over_W", "q_star_collapse", "theta_1", "q_star_vs_h_over_W", "kappa", "lambda_vs_h"];

  function campaignView(id) {
    const controller = new AbortController();
    const urls = [];
    let refreshes = 0;

    function renderCampaign(c) {
      $("campaign-id").textContent = c.id;
      $("campaign-name").textContent = `(${c.name})`;
      statusCell($("campaign-status"), c.state);
      $("campaign-members-n").textContent = String(c.members);
      $("campaign-finished").textContent = String(c.finished);
      $("campaign-progress").textContent = `${(100 * c.progress).toFixed(0)} %`;
      $("campaign-eta").textContent = c.eta_s === null ? "–" : `${c.eta_s.toFixed(0)} s`;
      $("campaign-estimate").textContent = `${num(c.estimate.cpu_s_total)} CPU s`;
      $("campaign-members").replaceChildren(...Object.entries(c.members_by_status).map(([status, jobs]) => {
        const li = document.createElement("li");
        li.dataset.status = status;
        li.dataset.count = String(jobs.length);
        const label = document.createElement("span");
        statusCell(label, status);
        li.append(label, `: ${jobs.length}`);
        for (const j of jobs) {
          const a = document.createElement("a");
          a.href = `#/jobs/${j}`;
          a.textContent = j;
          li.append(" ", a);
        }
        return li;
      }));
    }

    function row(cells, numeric) {
      const tr = document.createElement("tr");
      cells.forEach((text, i) => {
        const td = document.createElement("td");
        td.textContent = text;
        if (numeric.includes(i)) td.className = "num";
        tr.append(td);
      });
      return tr;
    }

    function renderFits(f) {
      $("campaign-fits").tBodies[0].replaceChildren(...f.fits.flatMap((fit) => {
        if (!fit.ok || fit.coefficients.length === 0) {
          const tr = row([fit.name, "–", "–", "–", "–", fit.reason || "not fitted"], []);
          tr.dataset.fit = fit.name;
          return [tr];
        }
        return fit.coefficients.map((k) => {
          const tr = row([fit.name, k.name, num(k.value, 4), num(k.uncertainty, 2), num(k.paper, 3), k.paper_note || ""], [2, 3, 4]);
          tr.dataset.fit = fit.name;
          tr.dataset.coefficient = k.name;
          if (typeof k.value === "number") tr.children[2].dataset.value = String(k.value);
          return tr;
        });
      }));
    }

    async function renderFigures() {
      // fetched with the token, shown from blob: addresses (an <img src> cannot send it)
      const blobs = await Promise.all(FIGURES.map((name) => api(`/v1/campaigns/${id}/figures/${name}.svg`, true)));
      if (controller.signal.aborted) return;
      for (const u of urls.splice(0)) URL.revokeObjectURL(u);
      $("campaign-figures").replaceChildren(...blobs.map((b, i) => {
        const fig = document.createElement("figure");
        fig.dataset.figure = FIGURES[i];
        fig.dataset.bytes = String(b.size);
        const img = document.createElement("img");
        const u = URL.createObjectURL(b);
        urls.push(u);
        img.src = u;
        img.alt = FIGURES[i];
        img.width = 520;
        fig.append(img);
        return fig;
      }));
    }

    async function refresh() {
      const [c, f] = await Promise.all([api(`/v1/campaigns/${id}`), api(`/v1/campaigns/${id}/fits`), showHealth()]);
      if (controller.signal.aborted) return;
      renderCampaign(c);
      renderFits(f);
      await renderFigures();
      if (controller.signal.aborted) return;
      refreshes += 1;
      $("campaign-view").dataset.refreshes = String(refreshes);
      $("campaign-view").dataset.state = c.state;
    }

    const scheduleRefresh = serialized(refresh, controller.signal);

    // every stored event of the campaign may change what the page shows: refetch
    const followCampaign = () => follow(`/v1/campaigns/${id}/events?stream=1`, 0, controller.signal, scheduleRefresh);

    $("campaign-view").hidden = false;
    delete $("campaign-view").dataset.refreshes;
    delete $("campaign-view").dataset.state;
    $("campaign-members").replaceChildren();
    $("campaign-fits").tBodies[0].replaceChildren();
    $("campaign-figures").replaceChildren();
    refresh().then(() => { showError(null); return followCampaign(); }).catch(showError);
    return {
      stop() {
        controller.abort();
        for (const u of urls.splice(0)) URL.revokeObjectURL(u);
        $("campaign-view").hidden = true;
      },
    };
  }

  // ---- routing

  function route() {
    if (view) view.stop();
    showError(null);
    const m = location.hash.match(/^#\/jobs\/([0-9a-f]{16})$/);
    const c = location.hash.match(/^#\/campaigns\/([0-9a-f]{16})$/);
    view = m ? jobView(m[1]) : c ? campaignView(c[1]) : jobsView();
  }

  $("token-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    token = $("token").value.trim();
    sessionStorage.setItem("chute-token", token);
    $("token-form").hidden = true;
    route();
  });
  window.addEventListener("hashchange", route);
  route();
})();
