// One sweep: its progress and a cancel button, the paper's figures, the f_c search's series and
// the jobs table (filtered by state, each job linking to its profiles). Polls while it runs.
import { ApiError, cancelSweep, getJson } from './api.js';
import { duration, el, num, rate } from './format.js';
import { figure } from './plot.js';
import { poll } from './poller.js';
import { progressBar, sweepRate, sweepState } from './sweep_list.js';
import {
  bracketFigure, f50Figure, fcCollapseFigure, fcFigure, fluxCollapseFigure, fluxFigure, pairColours,
  pressureFigure,
} from './sweep_plots.js';

const k_period_ms = 4000;
const k_states = ['queued', 'running', 'done', 'failed', 'cancelled'];

export function sweepPage(main, id) {
  const title = el('h1', {}, `Sweep ${id}`);
  const summary = el('div', { className: 'summary', 'aria-live': 'polite' });
  const cancelStatus = el('span', { role: 'status', className: 'cancel-status' });
  const cancelButton = el('button', { type: 'button', className: 'danger', id: 'cancel' }, 'Cancel sweep');
  const phiInput = el('input', { id: 'phi-c', type: 'number', step: 'any', min: '0', max: '0.95', placeholder: 'from the pressure fit' });
  const phiForm = el('form', { className: 'inline' },
    el('label', { for: 'phi-c' }, 'φc for the collapses '), phiInput, ' ', el('button', { type: 'submit' }, 'Apply'));
  const plots = el('div', { className: 'plots' });
  const search = el('div', { className: 'search' });
  const filter = el('select', { id: 'state-filter' }, el('option', { value: '' }, 'all states'),
    ...k_states.map((s) => el('option', { value: s }, s)));
  const jobsBody = el('tbody');
  const jobsStatus = el('p', { role: 'status', id: 'jobs-status' });
  const jobsTable = el('table', { className: 'jobs' },
    el('caption', {}, 'Jobs of this sweep (fc_search children included)'),
    el('thead', {}, el('tr', {}, ['job', 'state', 'φ0', 'H', 'f', 'seed', 'attempts', 'status', 'Q', 'failure reason', '']
      .map((h) => el('th', { scope: 'col' }, h)))),
    jobsBody);

  main.replaceChildren(title, summary, el('p', {}, cancelButton, ' ', cancelStatus),
    el('h2', {}, 'Figures'), phiForm, plots,
    search,
    el('h2', { id: 'jobs' }, 'Jobs'),
    el('p', {}, el('label', { for: 'state-filter' }, 'Show '), filter, ' ', el('a', { href: `/v1/sweeps/${id}/jobs`, id: 'jobs-json' }, 'JSON /jobs')),
    jobsStatus, el('div', { className: 'scroll' }, jobsTable));

  let signature = null;
  let finished = false;
  let searchState = null; // an fc_search submits more jobs while 'running'

  cancelButton.addEventListener('click', async () => {
    if (!window.confirm(`Cancel sweep ${id}? Queued jobs are dropped, running ones stop at their next heartbeat.`)) return;
    cancelStatus.textContent = 'cancelling…';
    try {
      const r = await cancelSweep(id);
      cancelStatus.textContent = `cancelled ${r.cancelled} queued, ${r.stopping} stopping, ${r.kept} kept for other sweeps`;
      signature = null;
      restart();
    } catch (e) {
      cancelStatus.textContent = e instanceof ApiError && e.status === 401
        ? 'the server needs the API token: enter it above, press Keep, and cancel again'
        : `cancel failed: ${e.message}`;
    }
  });
  phiForm.addEventListener('submit', (event) => { event.preventDefault(); signature = null; restart(); });
  filter.addEventListener('change', () => refreshJobs());

  let jobsRequest = 0; // answers to an older filter are dropped
  async function refreshJobs() {
    const state = filter.value;
    const query = state ? `?state=${state}` : '';
    const mine = ++jobsRequest;
    try {
      const answer = await getJson(`/v1/sweeps/${id}/jobs${query}`);
      if (mine !== jobsRequest) return;
      jobsBody.replaceChildren(...answer.jobs.map((j) => el('tr', { 'data-job': j.job_id, 'data-state': j.state },
        el('td', {}, String(j.job_id)),
        el('td', {}, el('span', { className: `state ${j.state}` }, j.state)),
        el('td', { className: 'num' }, num(j.phi0)),
        el('td', { className: 'num' }, num(j.H)),
        el('td', { className: 'num' }, num(j.f)),
        el('td', { className: 'num' }, j.seed ?? '–'),
        el('td', { className: 'num' }, `${j.attempts}/${j.max_attempts}`),
        el('td', {}, j.status ?? '–'),
        el('td', { className: 'num' }, num(j.Q)),
        el('td', { className: 'reason' }, j.reason ?? ''),
        el('td', {}, el('a', { href: `#/sweep/${id}/job/${j.job_id}` }, 'profiles')))));
      jobsStatus.textContent = `${answer.jobs.length} job${answer.jobs.length === 1 ? '' : 's'}${state ? ` ${state}` : ''}`;
    } catch (e) {
      jobsStatus.textContent = `Could not read the jobs: ${e.message}`;
    }
  }

  async function refreshFigures() {
    const query = phiInput.value ? `?phi_c=${encodeURIComponent(phiInput.value)}` : '';
    const [flux, pressure, fc, jobs] = await Promise.all([
      getJson(`/v1/sweeps/${id}/flux`), getJson(`/v1/sweeps/${id}/pressure`), getJson(`/v1/sweeps/${id}/fc`),
      getJson(`/v1/sweeps/${id}/jobs`)]);
    let collapse = null;
    let collapseError = 'φc is unknown until the pressure fit works (f = 0 points with P > 1e-5 at 2 or more φ0); or enter φc above';
    if (query || pressure.combined?.fit?.ok) {
      try {
        collapse = await getJson(`/v1/sweeps/${id}/collapse${query}`);
      } catch (e) {
        collapseError = e.message;
      }
    }
    const colourOf = pairColours(flux, fc);
    const figures = [fluxFigure(id, flux, colourOf), pressureFigure(id, pressure), fcFigure(id, fc)];
    if (collapse) {
      figures.push(fcCollapseFigure(id, collapse, query), fluxCollapseFigure(id, collapse, query, colourOf));
    } else {
      for (const [fid, name] of [['fc-collapse', 'f_c collapse (Eq. scaling_fc)'], ['flux-collapse', 'Flux collapse (Eq. scaling)']]) {
        figures.push({ id: fid, title: name, xLabel: '', yLabel: '', columns: ['x', 'y'], series: [],
          empty: `No collapse yet: ${collapseError}`, sources: [{ href: `/v1/sweeps/${id}/collapse${query}`, label: 'JSON /collapse' }] });
      }
    }
    // A search draws its runs' sides with the fitted band; a grid its bracket job by job.
    figures.push(fc.search ? f50Figure(id, fc.search, colourOf) : bracketFigure(id, jobs.jobs, colourOf));
    plots.replaceChildren(...figures.map(figure));
    searchState = fc.search?.state ?? null;
    renderSearch(fc.search);
  }

  // A search's series: f_c with its 95 % interval over fresh seeds, as jamflow fc says it.
  function intervalText(r) {
    if (r.f_c == null) return '–';
    return `${num(r.f_c)} [${num(r.ci_low)}, ${num(r.ci_high)}]${r.bounded ? '' : ' (open)'}`;
  }
  function renderSearch(s) {
    if (!s) { search.replaceChildren(); return; }
    search.replaceChildren(el('h2', {}, `f_c search: ${s.state}`),
      el('p', {}, `f_c = f_50 over fresh seeds, ${s.bisection_record ? 'from the runs of a stored bisection search (not advanced)' : `to a 95 % half-width of ${num(s.ci)}`}; μ_s ${num(s.mu_s)}; seeds ${s.seed_pool.first}..${s.seed_pool.last} (${s.seed_pool.size}); ${s.jobs_used} jobs used.`),
      el('div', { className: 'scroll' }, el('table', { className: 'search-series' },
        el('thead', {}, el('tr', {}, ['φ0', 'H', 'state', 'f estimate', 'f_c [95 %]', 'half-width', 'w', 'runs', 'seeds', 'jobs', 'reason'].map((h) => el('th', { scope: 'col' }, h)))),
        el('tbody', {}, ...s.series.map((r) => el('tr', {},
          el('td', { className: 'num' }, num(r.phi0)), el('td', { className: 'num' }, num(r.H)), el('td', {}, r.state),
          el('td', { className: 'num' }, num(r.f_estimate)), el('td', { className: 'num', title: r.estimate_reason ?? '' }, intervalText(r)),
          el('td', { className: 'num' }, num(r.half_width)), el('td', { className: 'num' }, num(r.w)),
          el('td', { className: 'num' }, r.runs), el('td', { className: 'num' }, r.seeds), el('td', { className: 'num' }, r.jobs),
          el('td', {}, r.reason ?? '')))))));
  }

  function renderSummary(sweep) {
    const c = sweep.counts;
    const state = sweepState(sweep);
    title.textContent = `Sweep ${sweep.id}: ${sweep.name}`;
    summary.dataset.state = state;
    summary.replaceChildren(
      el('p', {}, el('strong', {}, state), ' · ', progressBar(sweep), ' · ',
        `${rate(sweepRate(sweep, Date.now() / 1000)).replace('/s', 'particle-steps/s')} · ETA ${sweep.progress >= 1 ? '–' : duration(sweep.eta_s)}`),
      el('p', {}, `queued ${c.queued}, running ${c.running}, done ${c.done}, failed ${c.failed}, cancelled ${c.cancelled} of ${c.total}; kind ${sweep.kind}`,
        ' · ', el('a', { href: `/v1/sweeps/${sweep.id}` }, 'JSON')));
    cancelButton.disabled = Boolean(sweep.cancelled_at) || sweep.progress >= 1;
  }

  let poller = null;
  const restart = () => { poller?.stop(); finished = false; poller = poll(tick, k_period_ms); };
  async function tick() {
    let sweep;
    try {
      sweep = await getJson(`/v1/sweeps/${id}`);
    } catch (e) {
      summary.replaceChildren(el('p', { className: 'error' }, `Could not read sweep ${id}: ${e.message}`));
      return !(e instanceof ApiError && e.status === 404);
    }
    renderSummary(sweep);
    const next = JSON.stringify([sweep.counts, sweep.cancelled_at]);
    if (next !== signature) {
      signature = next;
      try {
        await refreshFigures();
      } catch (e) {
        plots.replaceChildren(el('p', { className: 'error' }, `Could not draw the figures: ${e.message}`));
        signature = null;
      }
    }
    await refreshJobs();
    const done = sweep.counts.queued + sweep.counts.running === 0 && sweep.progress >= 1 && searchState !== 'running';
    if (done) finished = true;
    main.dataset.finished = String(finished);
    return !finished;
  }
  restart();
  return { stop: () => poller?.stop() };
}
