// Remora's dashboard. Plain JavaScript, no build step; it talks only to the
// public REST API under /api/v1 (anything it shows, a script can get too).
'use strict';

// ---------- small helpers ----------

function el(tag, props, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(e.dataset, v);
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const k of kids.flat()) {
    if (k === null || k === undefined || k === false) continue;
    e.append(k instanceof Node ? k : document.createTextNode(String(k)));
  }
  return e;
}

// A number as Design-Expert prints it: 4 significant digits, exponent when small or large.
function fmt(v, digits = 4) {
  if (v === null || v === undefined) return '';
  if (typeof v !== 'number') return String(v);
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e-3 && a < 1e6) return String(Number(v.toPrecision(digits)));
  return v.toExponential(digits - 1);
}

function fmtP(p) {
  if (p === null || p === undefined) return '';
  return p < 1e-4 ? '< 0.0001' : p.toFixed(4);
}

function numCell(v, text) {
  return el('td', { class: 'num', dataset: v === null || v === undefined ? {} : { raw: String(v) } }, text ?? fmt(v));
}

function statusBadge(s) {
  return el('span', { class: `badge st-${s}`, 'data-status': s }, s);
}

function progressBar(p, label) {
  const pct = Math.round((p || 0) * 100);
  return el('span', { class: 'prog' },
    el('progress', { max: 100, value: pct, 'aria-label': label || 'progress' }), ` ${pct} %`);
}

const main = () => document.getElementById('main');

// Replaces a node's children, skipping the null/false of optional parts.
function put(node, ...kids) {
  node.replaceChildren(...kids.flat().filter((k) => k !== null && k !== undefined && k !== false));
}

function setPage(...kids) {
  put(main(), ...kids);
}

function loading(what) {
  return el('p', { class: 'muted', 'aria-busy': 'true' }, `Loading ${what}…`);
}

function alertBox(msg) {
  return el('div', { class: 'alert', role: 'alert' }, msg);
}

// ---------- the API ----------

class ApiError extends Error {
  constructor(status, problem) {
    super(problem?.detail || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
  }
}

const api = {
  token: sessionStorage.getItem('remora-token'),
  async request(method, path, body) {
    const headers = { Accept: 'application/json' };
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    if (method !== 'GET' && this.token) headers.Authorization = `Bearer ${this.token}`;
    const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    if (r.status === 401 && method !== 'GET') {
      const t = await askToken();
      if (t) return this.request(method, path, body);
    }
    const text = await r.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch { data = text; }
    if (!r.ok) throw new ApiError(r.status, typeof data === 'object' ? data : { detail: text });
    return data;
  },
  get(path) { return this.request('GET', path); },
  post(path, body) { return this.request('POST', path, body ?? {}); },
  del(path) { return this.request('DELETE', path); },
};

// Asks for the API token once per tab (when a mutation was refused with 401).
function askToken() {
  const d = document.getElementById('token-dialog');
  const input = document.getElementById('token-input');
  input.value = '';
  return new Promise((resolve) => {
    d.addEventListener('close', () => {
      if (d.returnValue === 'ok' && input.value) {
        api.token = input.value;
        sessionStorage.setItem('remora-token', api.token);
        resolve(api.token);
      } else resolve(null);
    }, { once: true });
    d.showModal();
    input.focus();
  });
}

// Server-sent event streams of the current page, closed when the page changes.
let streams = [];
function openStream(path, handlers) {
  const es = new EventSource(path);
  for (const [name, f] of Object.entries(handlers)) es.addEventListener(name, (e) => f(JSON.parse(e.data)));
  streams.push(es);
  return es;
}
function closeStreams() {
  for (const s of streams) s.close();
  streams = [];
}

// ---------- router ----------

const routes = [
  [/^#?\/?$/, pageStudies],
  [/^#\/new$/, pageNewStudy],
  [/^#\/studies\/([^/]+)$/, pageStudy],
  [/^#\/runs\/([^/]+)$/, pageRun],
];

// Bumped on every navigation: async work of a page that was left is dropped.
let pageGen = 0;
const pageAlive = () => { const g = pageGen; return () => g === pageGen; };

async function route() {
  pageGen += 1;
  closeStreams();
  const h = location.hash || '#/';
  for (const [re, page] of routes) {
    const m = h.match(re);
    if (m) {
      try { await page(...m.slice(1).map(decodeURIComponent)); } catch (e) { setPage(alertBox(`This page failed: ${e.message}`)); }
      return;
    }
  }
  setPage(el('h1', {}, 'Not found'), el('p', {}, el('a', { href: '#/' }, 'Back to the studies')));
}
window.addEventListener('hashchange', route);
window.addEventListener('DOMContentLoaded', route);

// ---------- studies list ----------

async function pageStudies() {
  document.title = 'Studies · Remora';
  setPage(el('h1', {}, 'Studies'), loading('the studies'));
  const alive = pageAlive();
  let list;
  try {
    list = await api.get('/api/v1/studies?limit=200');
    if (!alive()) return;
  } catch (e) {
    if (!alive()) return;
    setPage(el('h1', {}, 'Studies'), alertBox(`Could not list the studies: ${e.message}`));
    return;
  }
  const tbody = el('tbody');
  const rows = new Map();
  const rowOf = (s) => {
    const cancel = el('button', {
      'aria-label': `cancel ${s.name}`,
      onclick: async () => {
        cancel.disabled = true;
        try { update(await api.del(`/api/v1/studies/${s.id}`)); } catch (e) { cancel.after(el('span', { class: 'error' }, ` ${e.message}`)); }
      },
    }, 'Cancel');
    const tr = el('tr', { 'data-study': s.id },
      el('td', {}, el('a', { href: `#/studies/${s.id}` }, s.name)),
      el('td', { class: 'status' }, statusBadge(s.status)),
      el('td', { class: 'progress' }, progressBar(s.progress, `progress of ${s.name}`)),
      el('td', { class: 'counts num' }, `${s.counts.succeeded}/${Object.values(s.counts).reduce((a, b) => a + b, 0)}`),
      el('td', {}, new Date(s.created_ms).toLocaleString()),
      el('td', { class: 'act' }, ['succeeded', 'failed', 'cancelled'].includes(s.status) ? '' : cancel));
    return tr;
  };
  const update = (s) => {
    const old = rows.get(s.id);
    const tr = rowOf(s);
    rows.set(s.id, tr);
    if (old) old.replaceWith(tr); else tbody.prepend(tr);
    empty.hidden = rows.size > 0;
    table.hidden = rows.size === 0;
  };
  const table = el('table', { id: 'studies' },
    el('thead', {}, el('tr', {}, ['Name', 'Status', 'Progress', 'Runs done', 'Created', ''].map((t) => el('th', {}, t)))),
    tbody);
  const empty = el('div', { class: 'empty card' }, 'No studies yet. ', el('a', { href: '#/new' }, 'Create one'), '.');
  for (const s of list.items.slice().reverse()) update(s);
  empty.hidden = rows.size > 0;
  table.hidden = rows.size === 0;
  setPage(el('h1', {}, 'Studies'),
    el('div', { class: 'actions' }, el('a', { class: 'button', href: '#/new' }, 'New study'),
      el('span', { class: 'muted' }, `${list.total} in all; progress updates live.`)),
    empty, el('div', { class: 'scroll' }, table));
  openStream('/api/v1/events', { study: update });
}

// ---------- new study form ----------

const GOALS = ['maximize', 'minimize', 'target', 'in_range', 'none'];

async function pageNewStudy() {
  document.title = 'New study · Remora';
  setPage(el('h1', {}, 'New study'), loading('the templates'));
  const alive = pageAlive();
  let tpl;
  try { tpl = await api.get('/api/v1/templates'); } catch (e) {
    if (!alive()) return; setPage(alertBox(`Could not load the templates: ${e.message}`)); return; }
  if (!alive()) return;
  const form = el('form', { class: 'study', id: 'study-form', novalidate: true });
  const errs = new Map(); // field path -> element showing its error

  const field = (path, input) => {
    input.dataset.field = path;
    const msg = el('span', { class: 'field-error', id: `err-${path.replace(/[^a-z0-9]/gi, '_')}`, role: 'alert', hidden: true });
    input.setAttribute('aria-describedby', msg.id);
    errs.set(path, [input, msg]);
    return [input, msg];
  };
  const templateSel = el('select', { id: 'template' },
    tpl.studies.map((s, i) => el('option', { value: i }, `${s.name} (${s.file})`)));
  const name = el('input', { type: 'text', id: 'name' });
  const description = el('input', { type: 'text', id: 'description' });
  const designType = el('select', { id: 'design-type' }, ['bbd', 'ccd', 'factorial'].map((t) => el('option', { value: t }, t)));
  const center = el('input', { type: 'number', id: 'center-points', min: 0, step: 1 });
  const seed = el('input', { type: 'number', id: 'design-seed', min: 0, step: 1 });
  const fidelity = el('select', { id: 'fidelity' }, ['quick', 'paper'].map((t) => el('option', { value: t }, t)));
  const kindSel = el('select', { id: 'scenario-kind' }, tpl.scenarios.map((s) => el('option', { value: s.kind }, s.kind)));
  const scenario = el('textarea', { id: 'scenario', spellcheck: 'false' });
  const responses = el('input', { type: 'text', id: 'responses' });
  const factorsBody = el('tbody', { id: 'factors' });
  const goalsBody = el('tbody', { id: 'goals' });
  const formError = el('div', { id: 'form-error', role: 'alert' });

  const addFactor = (f = {}) => {
    const cells = ['name', 'unit', 'low', 'high', 'parameter'].map((k) => {
      const input = el('input', { type: ['low', 'high'].includes(k) ? 'number' : 'text', step: 'any', 'aria-label': `factor ${k}`, class: `f-${k}` });
      input.value = f[k] ?? '';
      return input;
    });
    const tr = el('tr', {}, cells.map((c) => el('td', {}, c)),
      el('td', {}, el('button', { type: 'button', 'aria-label': 'remove factor', onclick: () => { tr.remove(); renumber(); } }, '✕')));
    factorsBody.append(tr);
    renumber();
  };
  const addGoal = (g = {}) => {
    const resp = el('input', { type: 'text', class: 'g-response', 'aria-label': 'goal response' });
    resp.value = g.response ?? '';
    const goal = el('select', { class: 'g-goal', 'aria-label': 'goal' }, GOALS.map((x) => el('option', { value: x }, x)));
    goal.value = g.goal ?? 'maximize';
    const target = el('input', { type: 'number', step: 'any', class: 'g-target', 'aria-label': 'goal target' });
    target.value = g.target ?? '';
    const imp = el('input', { type: 'number', min: 1, max: 5, step: 1, class: 'g-importance', 'aria-label': 'goal importance' });
    imp.value = g.importance ?? 3;
    const tr = el('tr', {}, [resp, goal, target, imp].map((c) => el('td', {}, c)),
      el('td', {}, el('button', { type: 'button', 'aria-label': 'remove goal', onclick: () => { tr.remove(); renumber(); } }, '✕')));
    goalsBody.append(tr);
    renumber();
  };
  // every input carries the API path of its field, so a problem+json error lands beside it
  function renumber() {
    for (const [p, [input, msg]] of [...errs]) if (/^(factors|goals)\[/.test(p)) { msg.remove(); errs.delete(p); input.classList.remove('invalid'); }
    [...factorsBody.rows].forEach((tr, i) => ['name', 'unit', 'low', 'high', 'parameter'].forEach((k) => {
      const input = tr.querySelector(`.f-${k}`);
      const [, msg] = field(`factors[${i}].${k}`, input);
      input.after(msg);
    }));
    [...goalsBody.rows].forEach((tr, i) => ['response', 'goal', 'target', 'importance'].forEach((k) => {
      const input = tr.querySelector(`.g-${k}`);
      const [, msg] = field(`goals[${i}].${k}`, input);
      input.after(msg);
    }));
  }
  const fill = (spec) => {
    name.value = spec.name ?? '';
    description.value = spec.description ?? '';
    designType.value = spec.design?.type ?? 'bbd';
    center.value = spec.design?.center_points ?? 3;
    seed.value = spec.design?.seed ?? '';
    fidelity.value = spec.fidelity ?? 'quick';
    kindSel.value = spec.scenario?.kind ?? 'pulloff';
    scenario.value = JSON.stringify(spec.scenario ?? {}, null, 2);
    responses.value = (spec.responses ?? []).join(', ');
    put(factorsBody);
    put(goalsBody);
    (spec.factors ?? []).forEach(addFactor);
    (spec.goals ?? []).forEach(addGoal);
    clearErrors();
  };
  templateSel.addEventListener('change', () => fill(tpl.studies[templateSel.value].spec));
  kindSel.addEventListener('change', () => {
    const s = tpl.scenarios.find((x) => x.kind === kindSel.value);
    if (s) scenario.value = JSON.stringify(s.spec, null, 2);
  });

  const labelled = (text, input, msg, hint) => [el('label', { for: input.id }, text), input, hint ? el('span', { class: 'muted' }, ` ${hint}`) : null, msg];
  form.append(
    el('div', { class: 'card' },
      el('label', { for: 'template' }, 'Start from'), templateSel,
      ...labelled('Name', ...field('name', name)),
      ...labelled('Description', ...field('description', description)),
      el('div', { class: 'controls' },
        el('div', {}, ...labelled('Design', ...field('design.type', designType))),
        el('div', {}, ...labelled('Centre points', ...field('design.center_points', center))),
        el('div', {}, ...labelled('Run-order seed', ...field('design.seed', seed), '(optional)')),
        el('div', {}, ...labelled('Fidelity', ...field('fidelity', fidelity))))),
    el('div', { class: 'card' }, el('h2', {}, 'Factors'),
      el('p', { class: 'muted' }, 'Each factor drives one parameter of the scenario (a dotted path such as speed_m_s or ribs.strip_depth_mm) between its low and high level.'),
      el('div', { class: 'scroll' }, el('table', {}, el('thead', {}, el('tr', {}, ['Name', 'Unit', 'Low', 'High', 'Parameter', ''].map((t) => el('th', {}, t)))), factorsBody)),
      el('div', { class: 'actions' }, el('button', { type: 'button', id: 'add-factor', onclick: () => addFactor() }, 'Add factor'), field('factors', el('span'))[1])),
    el('div', { class: 'card' }, el('h2', {}, 'Scenario'),
      el('label', { for: 'scenario-kind' }, 'Replace with the default of'), kindSel,
      ...labelled('Scenario template (JSON)', ...field('scenario', scenario))),
    el('div', { class: 'card' }, el('h2', {}, 'Responses and goals'),
      ...labelled('Responses', ...field('responses', responses), 'comma-separated scalars of the scenario'),
      el('div', { class: 'scroll' }, el('table', {}, el('thead', {}, el('tr', {}, ['Response', 'Goal', 'Target', 'Importance', ''].map((t) => el('th', {}, t)))), goalsBody)),
      el('div', { class: 'actions' }, el('button', { type: 'button', id: 'add-goal', onclick: () => addGoal() }, 'Add goal'), field('goals', el('span'))[1])),
    formError,
    el('div', { class: 'actions' }, el('button', { class: 'primary', type: 'submit', id: 'submit' }, 'Create study')));

  function clearErrors() {
    put(formError);
    for (const [input, msg] of errs.values()) { msg.hidden = true; msg.textContent = ''; input.classList?.remove('invalid'); input.removeAttribute?.('aria-invalid'); }
  }
  // Shows an error beside the field the API (or the check here) names; a
  // path below a field (scenario.beaker_ml) goes to the nearest one shown.
  function showError(path, message) {
    let p = path || '';
    while (p && !errs.has(p)) p = p.replace(/(\.[^.[\]]*|\[\d+\])$/, '') === p ? '' : p.replace(/(\.[^.[\]]*|\[\d+\])$/, '');
    const hit = errs.get(p);
    if (!hit) { put(formError, alertBox(message)); return; }
    const [input, msg] = hit;
    msg.textContent = message;
    msg.hidden = false;
    input.classList?.add('invalid');
    input.setAttribute?.('aria-invalid', 'true');
  }
  const num = (input) => (input.value.trim() === '' ? undefined : Number(input.value));

  function collect() {
    const problems = [];
    const need = (cond, path, msg) => { if (!cond) problems.push([path, msg]); };
    const spec = { name: name.value.trim(), factors: [], design: { type: designType.value }, responses: [], goals: [], fidelity: fidelity.value };
    need(spec.name, 'name', 'a study needs a name');
    if (description.value.trim()) spec.description = description.value.trim();
    const c = num(center);
    need(c === undefined || (Number.isInteger(c) && c >= 0), 'design.center_points', 'a whole number ≥ 0');
    if (c !== undefined) spec.design.center_points = c;
    const sd = num(seed);
    need(sd === undefined || (Number.isInteger(sd) && sd >= 0), 'design.seed', 'a whole number ≥ 0, or empty');
    if (sd !== undefined) spec.design.seed = sd;
    [...factorsBody.rows].forEach((tr, i) => {
      const v = (k) => tr.querySelector(`.f-${k}`).value.trim();
      const f = { name: v('name'), unit: v('unit'), low: Number(v('low')), high: Number(v('high')), parameter: v('parameter') };
      need(f.name, `factors[${i}].name`, 'a factor needs a name');
      need(v('low') !== '' && Number.isFinite(f.low), `factors[${i}].low`, 'a number');
      need(v('high') !== '' && Number.isFinite(f.high), `factors[${i}].high`, 'a number');
      if (Number.isFinite(f.low) && Number.isFinite(f.high) && v('low') !== '' && v('high') !== '')
        need(f.low < f.high, `factors[${i}].high`, `must be above low (${f.low})`);
      need(f.parameter, `factors[${i}].parameter`, 'the scenario parameter this factor drives');
      spec.factors.push(f);
    });
    need(spec.factors.length > 0, 'factors', 'add at least one factor');
    try {
      spec.scenario = JSON.parse(scenario.value);
      need(spec.scenario && typeof spec.scenario === 'object' && !Array.isArray(spec.scenario), 'scenario', 'a JSON object');
    } catch (e) {
      problems.push(['scenario', `not JSON: ${e.message}`]);
    }
    spec.responses = responses.value.split(',').map((s) => s.trim()).filter(Boolean);
    need(spec.responses.length > 0, 'responses', 'name at least one response');
    [...goalsBody.rows].forEach((tr, i) => {
      const q = (k) => tr.querySelector(`.g-${k}`);
      const g = { response: q('response').value.trim(), goal: q('goal').value };
      need(spec.responses.includes(g.response), `goals[${i}].response`, 'one of the responses');
      const t = num(q('target'));
      if (g.goal === 'target') need(t !== undefined && Number.isFinite(t), `goals[${i}].target`, 'a target goal needs a number');
      if (t !== undefined) g.target = t;
      const imp = num(q('importance'));
      need(imp === undefined || (Number.isInteger(imp) && imp >= 1 && imp <= 5), `goals[${i}].importance`, '1 to 5');
      if (imp !== undefined) g.importance = imp;
      spec.goals.push(g);
    });
    return [spec, problems];
  }

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    clearErrors();
    const [spec, problems] = collect();
    if (problems.length) {
      for (const [p, m] of problems) showError(p, m);
      errs.get(problems[0][0])?.[0]?.focus?.();
      return;
    }
    const btn = document.getElementById('submit');
    btn.disabled = true;
    try {
      const r = await api.post('/api/v1/studies', spec);
      location.hash = `#/studies/${r.id}`;
    } catch (e) {
      btn.disabled = false;
      const p = e.problem || {};
      showError(p.field, p.detail || e.message);
      if (p.field) errs.get(p.field)?.[0]?.focus?.();
    }
  });
  setPage(el('h1', {}, 'New study'), form);
  fill(tpl.studies[0].spec);
}

// ---------- study page ----------

async function pageStudy(id) {
  setPage(loading('the study'));
  const alive0 = pageAlive();
  let study, spec;
  try {
    [study, spec] = await Promise.all([api.get(`/api/v1/studies/${id}`), api.get(`/api/v1/studies/${id}/spec`)]);
    if (!alive0()) return;
  } catch (e) {
    if (!alive0()) return;
    setPage(el('h1', {}, 'Study'), alertBox(e.status === 404 ? `There is no study ${id}.` : `Could not load the study: ${e.message}`));
    return;
  }
  document.title = `${study.name} · Remora`;
  const head = el('div', { id: 'study-head' });
  const runsBox = el('div', { id: 'runs', class: 'scroll' });
  const analysisBox = el('div', { id: 'analysis' });
  const optimumBox = el('div', { id: 'optimum' });
  const state = { response: study.responses[0], partial: false, analyzed: null };

  const renderHead = () => {
    const terminal = ['succeeded', 'failed', 'cancelled'].includes(study.status);
    const base = `/api/v1/studies/${id}`;
    put(head, 
      el('h1', {}, study.name),
      el('div', { class: 'actions' }, statusBadge(study.status), progressBar(study.progress, 'study progress'),
        el('span', { class: 'muted' }, Object.entries(study.counts).filter(([, n]) => n).map(([k, n]) => `${n} ${k}`).join(', ')),
        terminal ? null : el('button', { id: 'cancel-study', onclick: async () => { try { await api.del(base); refresh(); } catch (e) { head.append(alertBox(e.message)); } } }, 'Cancel study'),
        study.counts.failed ? el('button', { id: 'retry-study', onclick: async () => { try { await api.post(`${base}/retry`); refresh(); } catch (e) { head.append(alertBox(e.message)); } } }, 'Retry failed runs') : null),
      el('div', { class: 'actions' }, el('span', { class: 'muted' }, 'Export:'),
        el('a', { class: 'button', href: `${base}/runs.csv`, download: `${id}-runs.csv` }, 'Runs CSV'),
        el('a', { class: 'button', href: `${base}/runs?limit=1000`, target: '_blank' }, 'Runs JSON'),
        el('a', { class: 'button', href: `${base}/spec`, target: '_blank' }, 'Study JSON'),
        el('a', { class: 'button', href: `${base}/analysis?response=${encodeURIComponent(state.response)}`, target: '_blank' }, 'Analysis JSON'),
        el('a', { class: 'button', href: `${base}/optimum`, target: '_blank' }, 'Optimum JSON')),
      spec.description ? el('p', { class: 'muted' }, spec.description) : null);
  };

  const renderRuns = () => {
    const factors = spec.factors.map((f) => f.name);
    const rows = (study.runs || []).slice().sort((a, b) => a.std_order - b.std_order).map((r) =>
      el('tr', { 'data-std': r.std_order },
        el('td', { class: 'num' }, r.std_order), el('td', { class: 'num' }, r.run_order), el('td', { class: 'num' }, r.block),
        factors.map((f) => numCell(r.factors[f])),
        el('td', {}, statusBadge(r.status)), el('td', {}, progressBar(r.progress, `run ${r.std_order}`)),
        study.responses.map((k) => numCell(r.results?.[k])),
        el('td', {}, el('a', { href: `#/runs/${r.job_id}` }, 'run'), r.error ? el('div', { class: 'error' }, r.error) : null)));
    put(runsBox, el('h2', {}, 'Design'),
      el('table', { id: 'design-table' }, el('thead', {}, el('tr', {},
        ['Std', 'Run', 'Block'].map((t) => el('th', { class: 'num' }, t)),
        spec.factors.map((f) => el('th', { class: 'num' }, `${f.name}${f.unit ? ` [${f.unit}]` : ''}`)),
        el('th', {}, 'Status'), el('th', {}, 'Progress'), study.responses.map((k) => el('th', { class: 'num' }, k)), el('th', {}, ''))),
      el('tbody', {}, rows)));
  };

  let analysisSeq = 0;
  const renderAnalysis = async () => {
    const alive = pageAlive();
    const seq = ++analysisSeq;
    const current = () => alive() && seq === analysisSeq;
    const tabs = el('div', { class: 'tabs', role: 'tablist' }, study.responses.map((r) =>
      el('button', { role: 'tab', 'aria-selected': String(r === state.response), onclick: () => { state.response = r; renderHead(); renderAnalysis(); } }, r)));
    const done = study.status === 'succeeded';
    const partialToggle = done ? null : el('label', {}, el('input', { type: 'checkbox', id: 'partial', checked: state.partial, onchange: (e) => { state.partial = e.target.checked; renderAnalysis(); } }), ' analyse the runs finished so far');
    put(analysisBox, el('h2', {}, 'Analysis'), tabs, partialToggle, loading('the analysis'));
    let an;
    try {
      an = await api.get(`/api/v1/studies/${id}/analysis?response=${encodeURIComponent(state.response)}${!done && state.partial ? '&partial=true' : ''}`);
    } catch (e) {
      if (!current()) return;
      const msg = e.status === 409 ? `No analysis yet: ${e.message}` : `The analysis failed: ${e.message}`;
      put(analysisBox, el('h2', {}, 'Analysis'), tabs, partialToggle, el('div', { class: 'note', id: 'analysis-note' }, msg));
      return;
    }
    if (!current()) return;
    state.analyzed = an;
    put(analysisBox, el('h2', {}, 'Analysis'), tabs, partialToggle, ...analysisView(an, study, spec));
    drawAnalysisPlots(an, study, spec);
  };

  let optimumSeq = 0;
  const renderOptimum = async () => {
    if (study.status !== 'succeeded' || !spec.goals?.length) { put(optimumBox); return; }
    const alive = pageAlive();
    const seq = ++optimumSeq;
    const current = () => alive() && seq === optimumSeq;
    let o;
    try { o = await api.get(`/api/v1/studies/${id}/optimum`); } catch (e) {
      if (!current()) return;
      put(optimumBox, el('h2', {}, 'Optimum'), el('div', { class: 'note' }, `No optimum: ${e.message}`));
      return;
    }
    if (!current()) return;
    put(optimumBox, el('h2', {}, 'Optimum'), ...optimumView(o, spec));
  };

  let lastStatus = study.status;
  const alivePage = pageAlive();
  async function refresh() {
    const next = await api.get(`/api/v1/studies/${id}`);
    if (!alivePage()) return;
    study = next;
    renderHead();
    renderRuns();
    if (study.status !== lastStatus) {
      lastStatus = study.status;
      renderAnalysis();
      renderOptimum();
    }
  }
  renderHead();
  renderRuns();
  setPage(head, runsBox, analysisBox, optimumBox);
  renderAnalysis();
  renderOptimum();
  // live: the run table follows the study's own stream while it runs; the
  // all-studies stream also tells when its confirmation run starts and ends
  let pending = false;
  const onEvent = () => {
    if (pending) return;
    pending = true;
    setTimeout(async () => { pending = false; try { await refresh(); renderOptimum(); } catch { /* next event */ } }, 150);
  };
  if (!['succeeded', 'failed', 'cancelled'].includes(study.status)) {
    // the stream ends with `done`; closed then, or EventSource would reconnect to hear it again
    const es = openStream(`/api/v1/studies/${id}/events`, { progress: onEvent, done: () => { es.close(); onEvent(); } });
  }
  openStream('/api/v1/events', { study: (s) => { if (s.id === id) onEvent(); } });
}

const SOURCE_ORDER_NOTE = 'Terms with p < 0.05 are in bold and marked significant.';

function analysisView(an, study, spec) {
  const out = [];
  if (an.constant) {
    out.push(el('div', { class: 'note', id: 'constant-response' },
      el('strong', {}, `${an.response} is constant`), ` (${fmt(an.value, 6)} in all ${an.runs ?? ''} runs): there is no ANOVA to show. That is a finding of the model, not a failure. `,
      an.reason ? el('span', { class: 'muted' }, `(${an.reason})`) : null));
    return out;
  }
  if (an.estimable === false) {
    out.push(el('div', { class: 'note', id: 'not-estimable' }, `No fit of ${an.response}: ${an.reason}`));
    return out;
  }
  // ANOVA laid out as Design-Expert does
  const anovaRows = an.anova.map((r) => {
    const sig = r.p_value !== null && r.p_value < 0.05;
    const isTotal = r.source === 'Cor Total';
    const verdict = (r.source === 'Model' || r.source === 'Lack of Fit') && r.p_value !== null ? (sig ? 'significant' : 'not significant') : (sig ? 'significant' : '');
    return el('tr', { class: [sig ? 'sig' : '', isTotal ? 'total' : ''].join(' ').trim(), 'data-source': r.source },
      el('td', {}, r.source), numCell(r.sum_of_squares), numCell(r.df, String(r.df)), numCell(r.mean_square),
      numCell(r.f_value), numCell(r.p_value, fmtP(r.p_value)), el('td', {}, verdict));
  });
  out.push(el('h3', {}, `ANOVA for the ${an.model?.length ?? ''}-term model of ${an.response}`),
    el('div', { class: 'scroll' }, el('table', { id: 'anova' },
      el('thead', {}, el('tr', {}, ['Source', 'Sum of Squares', 'df', 'Mean Square', 'F-value', 'p-value', ''].map((t, i) => el('th', { class: i && i < 6 ? 'num' : '' }, t)))),
      el('tbody', {}, anovaRows))),
    el('p', { class: 'muted' }, SOURCE_ORDER_NOTE, an.fit_summary?.note ? ` ${an.fit_summary.note}` : ''));
  if (an.noise?.verdict) out.push(el('div', { class: 'note' }, an.noise.verdict));
  const fs = an.fit_statistics || {};
  out.push(el('h3', {}, 'Fit statistics'), el('table', { id: 'fit-stats' }, el('tbody', {},
    [['Std. Dev.', fs.std_dev], ['Mean', fs.mean], ['C.V. %', fs.cv_percent], ['R²', fs.r_squared], ['Adjusted R²', fs.adj_r_squared],
      ['Predicted R²', fs.pred_r_squared], ['Adeq Precision', fs.adeq_precision], ['PRESS', fs.press]]
      .map(([k, v]) => el('tr', { 'data-stat': k }, el('th', {}, k), numCell(v))))));
  out.push(el('h3', {}, 'Final equation in terms of coded factors'), el('div', { class: 'eq', id: 'eq-coded' }, equation(an.response, an.equation_coded, an.terms, (t) => t)));
  const names = an.factors.map((f) => f.name);
  out.push(el('p', { class: 'muted' }, an.factors.map((f, i) => `${String.fromCharCode(65 + i)} = ${f.name}`).join(', ')));
  out.push(el('h3', {}, 'Final equation in terms of actual factors'), el('div', { class: 'eq', id: 'eq-actual' }, equation(an.response, an.equation_actual, an.terms, (t) => t.replace(/[A-Z]/g, (c) => ` × ${names[c.charCodeAt(0) - 65]}`).replace(/^ × /, '').replace(/\^2/, '²'))));
  out.push(el('h3', {}, 'Diagnostics'), el('div', { class: 'grid2' },
    el('div', { class: 'plot', id: 'plot-pred-actual' }), el('div', { class: 'plot', id: 'plot-resid-order' }),
    el('div', { class: 'plot', id: 'plot-normal' }), el('div', { class: 'plot', id: 'plot-boxcox' })));
  if (an.box_cox) out.push(el('p', { class: 'muted', id: 'boxcox-note' }, `Box–Cox: best λ = ${fmt(an.box_cox.best_lambda)} (95 % interval ${fmt(an.box_cox.ci_low)} to ${fmt(an.box_cox.ci_high)}); recommended transform: ${an.box_cox.recommendation}.`));
  // response surface
  const sx = el('select', { id: 'surface-x', 'aria-label': 'x-axis factor' }, names.map((n, i) => el('option', { value: i }, n)));
  const sy = el('select', { id: 'surface-y', 'aria-label': 'y-axis factor' }, names.map((n, i) => el('option', { value: i }, n)));
  sy.value = names.length > 1 ? 1 : 0;
  const holds = an.factors.map((f, i) => {
    const input = el('input', { type: 'range', min: f.low, max: f.high, step: (f.high - f.low) / 100, value: (f.low + f.high) / 2, 'aria-label': `hold ${f.name} at`, 'data-factor': i });
    const shown = el('span', { class: 'muted' }, fmt((f.low + f.high) / 2));
    input.addEventListener('input', () => { shown.textContent = fmt(Number(input.value)); });
    return [el('label', { class: 'hold', 'data-factor': i }, `${f.name}: `, input, ' ', shown), input];
  });
  out.push(el('h3', {}, 'Response surface'),
    el('div', { class: 'controls', id: 'surface-controls' }, el('label', {}, 'X axis ', sx), el('label', {}, 'Y axis ', sy), holds.map((h) => h[0])),
    el('div', { class: 'grid2' }, el('div', { class: 'plot tall', id: 'plot-contour' }), el('div', { class: 'plot tall', id: 'plot-surface' })),
    el('h3', {}, 'Perturbation'), el('div', { class: 'plot', id: 'plot-perturbation' }));
  const redraw = () => drawSurface(an, study, Number(sx.value), Number(sy.value), holds.map((h) => Number(h[1].value)));
  for (const c of [sx, sy, ...holds.map((h) => h[1])]) c.addEventListener('change', redraw);
  return out;
}

function equation(resp, eq, terms, label) {
  const lines = [`${resp} =`];
  for (const t of terms) {
    const v = eq[t];
    if (v === undefined) continue;
    const s = v < 0 ? '-' : '+';
    lines.push(`  ${s}${fmt(Math.abs(v), 6)}${t === 'Intercept' ? '' : ` ${label(t)}`}`);
  }
  return lines.join('\n');
}

// The fitted model at coded factor values x.
function predictCoded(an, x) {
  let y = 0;
  an.model.forEach((m, i) => {
    let t = an.coefficients[i].estimate;
    m.powers.forEach((p, j) => { if (p) t *= x[j] ** p; });
    y += t;
  });
  return y;
}
const toCoded = (f, v) => (v - (f.low + f.high) / 2) / ((f.high - f.low) / 2);
const layoutBase = (title, x, y) => ({ title: { text: title, font: { size: 14 } }, margin: { l: 70, r: 20, t: 40, b: 50 }, xaxis: { title: { text: x } }, yaxis: { title: { text: y } } });
const plotCfg = { displaylogo: false, responsive: true };

// Abramowitz–Stegun-grade inverse normal (Acklam), for the normal probability plot.
function qnorm(p) {
  const a = [-3.969683028665376e1, 2.209460984245205e2, -2.759285104469687e2, 1.38357751867269e2, -3.066479806614716e1, 2.506628277459239];
  const b = [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
  const c = [-7.784894002430293e-3, -3.223964580411365e-1, -2.400758277161838, -2.549732539343734, 4.374664141464968, 2.938163982698783];
  const d = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
  const lo = 0.02425;
  if (p < lo) { const q = Math.sqrt(-2 * Math.log(p)); return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1); }
  if (p > 1 - lo) return -qnorm(1 - p);
  const q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

function drawAnalysisPlots(an, study, spec) {
  if (an.constant || an.estimable === false || typeof Plotly === 'undefined') return;
  const dg = an.diagnostics || [];
  const all = [...dg.map((d) => d.actual), ...dg.map((d) => d.predicted)];
  const lo = Math.min(...all), hi = Math.max(...all);
  Plotly.newPlot('plot-pred-actual', [
    { x: dg.map((d) => d.actual), y: dg.map((d) => d.predicted), mode: 'markers', type: 'scatter', name: 'runs', text: dg.map((d) => `run ${d.run}`) },
    { x: [lo, hi], y: [lo, hi], mode: 'lines', name: 'y = x', line: { dash: 'dot', color: '#888' } }],
  { ...layoutBase('Predicted vs actual', 'actual', 'predicted'), showlegend: false }, plotCfg);
  // the diagnostics follow the succeeded design points in standard order
  const done = (study.runs || []).filter((r) => r.status === 'succeeded').sort((a, b) => a.std_order - b.std_order);
  const byOrder = dg.map((d, i) => [done[i]?.run_order ?? d.run, d.externally_studentized ?? d.residual]).sort((a, b) => a[0] - b[0]);
  const order = byOrder.map((p) => p[0]);
  const res = dg.map((d) => d.externally_studentized ?? d.residual);
  const lim = an.diagnostics?.length ? 3.5 : 0;
  Plotly.newPlot('plot-resid-order', [
    { x: order, y: byOrder.map((p) => p[1]), mode: 'markers+lines', type: 'scatter', line: { color: '#9ab' }, marker: { color: '#0b5fa5' } }],
  { ...layoutBase('Residuals vs run order', 'run order', 'externally studentized residual'), showlegend: false,
    shapes: [lim, -lim].map((y) => ({ type: 'line', xref: 'paper', x0: 0, x1: 1, y0: y, y1: y, line: { color: '#b3261e', dash: 'dash' } })) }, plotCfg);
  const sorted = res.map((v, i) => [v, i]).filter(([v]) => Number.isFinite(v)).sort((a, b) => a[0] - b[0]);
  const n = sorted.length;
  Plotly.newPlot('plot-normal', [
    { x: sorted.map(([v]) => v), y: sorted.map((_, k) => qnorm((k + 1 - 0.375) / (n + 0.25))), mode: 'markers', type: 'scatter', text: sorted.map(([, i]) => `run ${dg[i].run}`) }],
  { ...layoutBase('Normal probability of residuals', 'externally studentized residual', 'normal quantile'), showlegend: false }, plotCfg);
  const bc = an.box_cox;
  if (bc && bc.curve?.length) {
    Plotly.newPlot('plot-boxcox', [
      { x: bc.curve.map((p) => p[0]), y: bc.curve.map((p) => p[1]), mode: 'lines', name: 'ln(residual SS)' },
      { x: [bc.best_lambda], y: [bc.ln_rss_best], mode: 'markers', name: 'best λ', marker: { color: '#1d7a3a', size: 9 } },
      { x: [1], y: [bc.ln_rss_current], mode: 'markers', name: 'current (λ = 1)', marker: { color: '#0b5fa5', size: 9 } }],
    { ...layoutBase('Box–Cox', 'λ', 'ln(residual SS)'),
      shapes: [{ type: 'line', xref: 'paper', x0: 0, x1: 1, y0: bc.ln_rss_limit, y1: bc.ln_rss_limit, line: { color: '#b3261e', dash: 'dash' } }] }, plotCfg);
  } else {
    put(document.getElementById('plot-boxcox'), el('p', { class: 'empty' }, 'Box–Cox needs a strictly positive response.'));
  }
  const f = an.factors;
  drawSurface(an, study, 0, f.length > 1 ? 1 : 0, f.map((x) => (x.low + x.high) / 2));
}

function drawSurface(an, study, ix, iy, held) {
  const f = an.factors;
  const N = 41;
  const gx = Array.from({ length: N }, (_, k) => f[ix].low + (f[ix].high - f[ix].low) * k / (N - 1));
  const gy = Array.from({ length: N }, (_, k) => f[iy].low + (f[iy].high - f[iy].low) * k / (N - 1));
  const z = gy.map((vy) => gx.map((vx) => {
    const actual = held.slice();
    actual[ix] = vx;
    actual[iy] = vy;
    return predictCoded(an, actual.map((v, j) => toCoded(f[j], v)));
  }));
  const label = (i) => `${f[i].name}${f[i].unit ? ` [${f[i].unit}]` : ''}`;
  const pts = (study.runs || []).filter((r) => r.results && r.results[an.response] !== undefined);
  const same = ix === iy;
  Plotly.newPlot('plot-contour', [
    { type: 'contour', x: gx, y: gy, z, colorscale: 'Viridis', contours: { coloring: 'heatmap', showlabels: true }, colorbar: { title: { text: an.response } } },
    { type: 'scatter', mode: 'markers', name: 'design points', x: pts.map((r) => r.factors[f[ix].name]), y: pts.map((r) => r.factors[f[iy].name]),
      marker: { color: '#fff', size: 9, line: { color: '#000', width: 1.5 } }, text: pts.map((r) => `std ${r.std_order}: ${fmt(r.results[an.response])}`) }],
  { ...layoutBase(same ? 'Pick two different factors' : `${an.response}: contour`, label(ix), label(iy)), showlegend: false }, plotCfg);
  try {
    Plotly.newPlot('plot-surface', [
      { type: 'surface', x: gx, y: gy, z, colorscale: 'Viridis', showscale: false },
      { type: 'scatter3d', mode: 'markers', x: pts.map((r) => r.factors[f[ix].name]), y: pts.map((r) => r.factors[f[iy].name]), z: pts.map((r) => r.results[an.response]), marker: { size: 3, color: '#b3261e' } }],
    { title: { text: `${an.response}: 3D surface`, font: { size: 14 } }, margin: { l: 0, r: 0, t: 40, b: 0 }, showlegend: false,
      scene: { xaxis: { title: { text: label(ix) } }, yaxis: { title: { text: label(iy) } }, zaxis: { title: { text: an.response } } } }, plotCfg);
  } catch (e) {
    put(document.getElementById('plot-surface'), el('p', { class: 'empty' }, `The 3D view needs WebGL (${e.message}).`));
  }
  // perturbation: each factor from −1 to +1 (coded), the others at the held values
  const ref = held.map((v, j) => toCoded(f[j], v));
  const dev = Array.from({ length: 41 }, (_, k) => -1 + 2 * k / 40);
  Plotly.newPlot('plot-perturbation', f.map((fi, j) => ({
    type: 'scatter', mode: 'lines', name: `${String.fromCharCode(65 + j)}: ${fi.name}`, x: dev,
    y: dev.map((d) => { const x = ref.slice(); x[j] = d; return predictCoded(an, x); }),
  })), layoutBase('Perturbation (others at the held values)', 'deviation from the reference point (coded units)', an.response), plotCfg);
}

function optimumView(o, spec) {
  const out = [];
  if (o.reason) out.push(el('div', { class: 'note' }, o.reason));
  for (const w of o.warnings || []) out.push(el('div', { class: 'note' }, w));
  const sols = o.solutions || [];
  if (!sols.length) { out.push(el('p', { class: 'muted' }, 'No solution.')); return out; }
  const responses = Object.keys(sols[0].predicted);
  out.push(el('div', { class: 'scroll' }, el('table', { id: 'solutions' },
    el('thead', {}, el('tr', {}, el('th', {}, '#'), o.factors.map((f) => el('th', { class: 'num' }, f)), responses.map((r) => el('th', { class: 'num' }, `${r} (predicted)`)), el('th', { class: 'num' }, 'Desirability'))),
    el('tbody', {}, sols.slice(0, 10).map((s) => el('tr', {}, el('td', {}, s.rank), o.factors.map((f) => numCell(s.factors[f])), responses.map((r) => numCell(s.predicted[r])), numCell(s.desirability)))))));
  const c = o.confirmation;
  if (c) {
    const rows = (c.checks || []).map((k) => el('tr', { 'data-response': k.response }, el('td', {}, k.response), numCell(k.predicted), numCell(k.pi_low), numCell(k.pi_high), numCell(k.observed_mean),
      el('td', {}, el('span', { class: k.inside ? 'inside' : 'outside' }, k.inside ? 'inside the PI' : 'outside the PI'))));
    out.push(el('h3', {}, 'Confirmation run at the optimum'),
      el('p', {}, statusBadge(c.status), ' ', c.job_id ? el('a', { href: `#/runs/${c.job_id}` }, 'open the run') : null),
      rows.length ? el('table', { id: 'confirmation' }, el('thead', {}, el('tr', {}, ['Response', 'Predicted', '95 % PI low', '95 % PI high', 'Observed', ''].map((t) => el('th', {}, t)))), el('tbody', {}, rows)) : null);
  } else if (spec.goals?.length) {
    out.push(el('p', { class: 'muted' }, 'The confirmation run is queued when the optimum is known.'));
  }
  return out;
}

// ---------- run page ----------

async function pageRun(jobId) {
  setPage(loading('the run'));
  const alive = pageAlive();
  let job;
  try { job = await api.get(`/api/v1/jobs/${jobId}`); } catch (e) {
    if (!alive()) return;
    setPage(el('h1', {}, 'Run'), alertBox(e.status === 404 ? `There is no run ${jobId}.` : `Could not load the run: ${e.message}`));
    return;
  }
  if (!alive()) return;
  document.title = `Run ${jobId.slice(0, 8)} · Remora`;
  const head = el('div', {},
    el('h1', {}, `Run ${jobId.slice(0, 8)}`),
    el('div', { class: 'actions' }, statusBadge(job.status ?? job.state), progressBar(job.progress, 'run progress'),
      job.study_id ? el('a', { href: `#/studies/${job.study_id}` }, 'back to the study') : null,
      el('a', { class: 'button', href: `/api/v1/jobs/${jobId}/result`, target: '_blank' }, 'Result JSON')),
    job.error ? alertBox(job.error) : null);
  const state = job.status ?? job.state;
  if (state !== 'succeeded') {
    setPage(head, el('div', { class: 'note' }, state === 'failed' || state === 'cancelled' ? `This run ${state}; it has no result.` : 'The run has not finished; this page reloads when it does.'));
    if (state === 'queued' || state === 'running') setTimeout(() => { if (location.hash === `#/runs/${jobId}`) route(); }, 2000);
    return;
  }
  let r;
  try { r = await api.get(`/api/v1/jobs/${jobId}/result`); } catch (e) { if (alive()) setPage(head, alertBox(`Could not load the result: ${e.message}`)); return; }
  if (!alive()) return;
  const series = Object.keys(r.series || {});
  const maps = Object.keys(r.maps || {});
  const scal = el('table', { id: 'scalars' }, el('tbody', {}, Object.entries(r.scalars).map(([k, v]) => el('tr', {}, el('th', {}, k), numCell(v, fmt(v, 6))))));
  const perf = r.performance || {};
  setPage(head,
    el('h2', {}, `${r.kind} result`), scal,
    series.length ? el('h2', {}, 'Over time') : null,
    el('div', { class: 'grid2' }, series.map((k) => el('div', { class: 'plot', id: `series-${k}` })),
      r.series?.force_n && r.series?.separation_m ? el('div', { class: 'plot', id: 'series-force-separation' }) : null),
    maps.length ? el('h2', {}, 'Maps') : null,
    el('div', { class: 'grid2' }, maps.map((k) => el('div', { class: 'plot tall', id: `map-${k}` }))),
    el('h2', {}, 'Final state'),
    r.final_state ? el('p', { class: 'muted' }, `${r.final_state.particle_count} particles at t = ${fmt(r.final_state.time_s)} s${r.final_state.particles_every > 1 ? ` (every ${r.final_state.particles_every}th drawn)` : ''}, ${r.final_state.walls.length} walls.`) : el('p', { class: 'muted' }, 'This result has no final state (it was run before results kept one).'),
    el('div', { class: 'grid2' }, el('div', { class: 'plot tall', id: 'view-3d' }), el('div', { class: 'plot tall', id: 'view-tape' })),
    el('h2', {}, 'Performance'),
    el('table', { id: 'performance' }, el('tbody', {}, [['particles', perf.particles], ['steps', perf.steps], ['time step (s)', perf.time_step_s], ['wall time (s)', perf.wall_s], ['particle-steps/s', perf.particle_steps_per_s]]
      .map(([k, v]) => el('tr', {}, el('th', {}, k), numCell(v))))),
    el('h2', {}, 'Manifest'),
    el('details', {}, el('summary', {}, 'The run\'s manifest (engine, conventions, materials, spec)'), el('pre', { class: 'json', id: 'manifest' }, JSON.stringify(r.manifest, null, 2))));
  if (typeof Plotly === 'undefined') return;
  for (const k of series) {
    const s = r.series[k];
    Plotly.newPlot(`series-${k}`, [{ x: s.t_s, y: s.values, mode: 'lines', type: 'scatter' }], layoutBase(k, 'time (s)', k), plotCfg);
  }
  if (r.series?.force_n && r.series?.separation_m) {
    Plotly.newPlot('series-force-separation', [{ x: r.series.separation_m.values, y: r.series.force_n.values, mode: 'lines' }], layoutBase('force against separation', 'separation (m)', 'force (N)'), plotCfg);
  }
  for (const k of maps) {
    const m = r.maps[k];
    const z = Array.from({ length: m.ny }, (_, j) => m.values.slice(j * m.nx, (j + 1) * m.nx));
    Plotly.newPlot(`map-${k}`, [{ type: 'heatmap', x: m.x_mm, y: m.y_mm, z, colorscale: 'Viridis', colorbar: { title: { text: k } } }],
      { ...layoutBase(k, 'x (mm)', 'y (mm)'), yaxis: { title: { text: 'y (mm)' }, scaleanchor: 'x' } }, plotCfg);
  }
  const fs = r.final_state;
  if (!fs) return;
  const wallTrace = (w, opacity) => ({
    type: 'mesh3d', x: w.vertices_mm.map((v) => v[0]), y: w.vertices_mm.map((v) => v[1]), z: w.vertices_mm.map((v) => v[2]),
    i: w.triangles.map((t) => t[0]), j: w.triangles.map((t) => t[1]), k: w.triangles.map((t) => t[2]), opacity, name: `${w.shape} (${w.material})`, color: '#8aa0b6', flatshading: true,
  });
  try {
    const rmax = Math.max(...fs.radius_mm, 1e-9);
    Plotly.newPlot('view-3d', [
      { type: 'scatter3d', mode: 'markers', x: fs.x_mm, y: fs.y_mm, z: fs.z_mm, name: 'particles',
        marker: { size: fs.radius_mm.map((q) => 2 + 5 * q / rmax), color: fs.z_mm, colorscale: 'Viridis', opacity: 0.9 } },
      ...fs.walls.map((w) => wallTrace(w, 0.25))],
    { title: { text: 'Particles and walls at the end (mm)', font: { size: 14 } }, margin: { l: 0, r: 0, t: 40, b: 0 }, showlegend: false, scene: { aspectmode: 'data' } }, plotCfg);
    const tape = fs.walls.filter((w) => w.shape === 'ribbed');
    if (tape.length) {
      // the ribs are millimetres high on a tape centimetres long: the height is drawn 4× taller
      const vs = tape.flatMap((w) => w.vertices_mm);
      const span = (k) => Math.max(...vs.map((v) => v[k])) - Math.min(...vs.map((v) => v[k])) || 1;
      const big = Math.max(span(0), span(1));
      Plotly.newPlot('view-tape', tape.map((w) => ({ ...wallTrace(w, 1), intensity: w.vertices_mm.map((v) => v[2]), colorscale: [[0, '#5d7288'], [1, '#e8eef4']], showscale: false })),
        { title: { text: 'The ribbed tape (mm; height ×4)', font: { size: 14 } }, margin: { l: 0, r: 0, t: 40, b: 0 },
          scene: { aspectmode: 'manual', aspectratio: { x: span(0) / big, y: span(1) / big, z: Math.min(1, 4 * span(2) / big) }, camera: { eye: { x: 0.9, y: -1.3, z: 0.8 } } } }, plotCfg);
    } else {
      put(document.getElementById('view-tape'), el('p', { class: 'empty' }, 'This scenario has no ribbed tape.'));
    }
  } catch (e) {
    put(document.getElementById('view-3d'), el('p', { class: 'empty' }, `The 3D view needs WebGL (${e.message}).`));
  }
}
