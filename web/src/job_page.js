// One job: its state, attempts and events, and from its result the z-profiles u(z), phi(z),
// sigma(z) and p(z) (section IV of the paper) and the Q(t) trace when the result carries one.
import { getJson } from './api.js';
import { el, num, pairLabel, when } from './format.js';
import { figure } from './plot.js';
import { poll } from './poller.js';

const k_period_ms = 4000;

function column(profile, name) {
  const z = profile?.z;
  const v = profile?.[name];
  if (!Array.isArray(z) || !Array.isArray(v)) return [];
  return z.map((x, i) => [x, v[i]]).filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y));
}

export function profileFigures(jobId, result) {
  const scene = result.scene ?? {};
  const label = `${pairLabel(scene.phi0, scene.H)}, f = ${num(scene.f)}`;
  const source = [{ href: `/v1/jobs/${jobId}`, label: 'JSON /v1/jobs' }];
  const spec = (id, title, yLabel, yName, series, caption) => ({
    id, title, xLabel: 'z [d0]', yLabel, xLog: false, yLog: false, columns: ['z', yName], series,
    sources: source, csvName: `job-${jobId}-${id}`, caption,
  });
  const stress = result.stress_profile;
  const figures = [
    spec('velocity', 'Velocity profile u(z)', 'u [d0 √(k/m0)]', 'u',
      [{ label, style: 'linepoints', colourIndex: 0, points: column(result.velocity_profile, 'u') }],
      'Mass-weighted mean v_x per bin over the averaging window.'),
    spec('packing', 'Packing profile φ(z)', 'φ (area fraction)', 'phi',
      [{ label, style: 'linepoints', colourIndex: 0, points: column(result.packing_profile, 'phi') }]),
    spec('shear-stress', 'Shear stress σ(z) = σ_xz', 'σ_xz [f0/d0]', 'sigma_xz', [
      { label, style: 'linepoints', colourIndex: 0, points: column(stress, 'sigma_xz') },
      { label: 'contact part', style: 'line', colourIndex: 1, points: column(stress, 'sigma_xz_contact') },
      { label: 'kinetic part', style: 'line', colourIndex: 2, points: column(stress, 'sigma_xz_kinetic') }],
      'Irving-Kirkwood; dσ/dz = −ρ_s φ f (Eq. x).'),
    spec('pressure-profile', 'Normal stress p(z) = σ_zz', 'p [f0/d0]', 'sigma_zz', [
      { label, style: 'linepoints', colourIndex: 0, points: column(stress, 'sigma_zz') },
      { label: 'contact part', style: 'line', colourIndex: 1, points: column(stress, 'sigma_zz_contact') },
      { label: 'kinetic part', style: 'line', colourIndex: 2, points: column(stress, 'sigma_zz_kinetic') }],
      'Compression positive; uniform in a steady flow (Eq. z).'),
  ];
  const trace = result.flux_trace;
  if (trace && Array.isArray(trace.t) && Array.isArray(trace.Q)) {
    const points = trace.t.map((t, i) => [t, trace.Q[i]]).filter(([t, q]) => Number.isFinite(t) && Number.isFinite(q));
    figures.push({
      id: 'flux-trace', title: 'Mass flux Q(t) during production', xLabel: 't [√(m0/k)] since the switch to f',
      yLabel: 'Q [√(m0 k)]', xLog: false, yLog: false, columns: ['t', 'Q'], sources: source, csvName: `job-${jobId}-flux-trace`,
      series: [{ label, style: 'line', colourIndex: 0, points }],
      vlines: Number.isFinite(result.window?.start_time) ? [{ x: result.window.start_time, label: 'averaging window' }] : [],
      caption: trace.block ? `Block means of ${trace.block} samples.` : '',
    });
  }
  return figures;
}

export function jobPage(main, sweepId, jobId) {
  const title = el('h1', {}, `Job ${jobId}`);
  const facts = el('div', { className: 'facts' });
  const plots = el('div', { className: 'plots' });
  const events = el('div');
  main.replaceChildren(title, facts, el('p', {}, el('a', { href: `#/sweep/${sweepId}` }, `back to sweep ${sweepId}`), ' · ',
    el('a', { href: `/v1/jobs/${jobId}` }, 'JSON')), el('h2', {}, 'Profiles'), plots, el('h2', {}, 'Events'), events);
  let shown = null;
  return poll(async () => {
    let job;
    try {
      job = await getJson(`/v1/jobs/${jobId}`);
    } catch (e) {
      facts.replaceChildren(el('p', { className: 'error' }, `Could not read job ${jobId}: ${e.message}`));
      return e.status !== 404;
    }
    const s = job.scene ?? {};
    title.textContent = `Job ${jobId}: φ0 = ${num(s.phi0)}, H = ${num(s.H)}, f = ${num(s.f)}`;
    main.dataset.jobState = job.state;
    const r = job.result;
    facts.replaceChildren(el('dl', {},
      el('dt', {}, 'state'), el('dd', {}, job.state),
      el('dt', {}, 'attempts'), el('dd', {}, `${job.attempts} of ${job.max_attempts}`),
      el('dt', {}, 'result'), el('dd', {}, r ? `${r.status} (${r.stop_reason}); Q = ${num(r.Q)} ± ${num(r.Q_err)}, P = ${num(r.plate_pressure)}` : 'none yet'),
      job.last_error ? [el('dt', {}, 'last error'), el('dd', {}, job.last_error)] : []));
    if (r && shown !== job.updated_at) {
      shown = job.updated_at;
      plots.replaceChildren(...profileFigures(jobId, r).map(figure));
    } else if (!r) {
      plots.replaceChildren(el('p', {}, 'The profiles appear when the job has a result.'));
    }
    events.replaceChildren(el('div', { className: 'scroll' }, el('table', {},
      el('thead', {}, el('tr', {}, ['at', 'from', 'to', 'reason', 'worker'].map((h) => el('th', { scope: 'col' }, h)))),
      el('tbody', {}, ...(job.events ?? []).map((e) => el('tr', {},
        el('td', {}, when(e.at)), el('td', {}, e.from ?? ''), el('td', {}, e.to ?? ''), el('td', {}, e.reason ?? ''), el('td', {}, e.worker ?? '')))))));
    return !r || job.state === 'running' || job.state === 'queued';
  }, k_period_ms);
}
