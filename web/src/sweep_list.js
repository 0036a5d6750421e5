// The first page: every sweep, newest first, with its state, progress, rate and ETA,
// refreshed every few seconds from GET /v1/sweeps.
import { getJson } from './api.js';
import { duration, el, rate, when } from './format.js';
import { poll } from './poller.js';

const k_period_ms = 3000;

export function sweepState(sweep) {
  const c = sweep.counts;
  if (sweep.cancelled_at) return c.running > 0 ? 'cancelling' : 'cancelled';
  if (c.running > 0) return 'running';
  if (c.queued > 0) return c.done + c.failed > 0 ? 'running' : 'queued';
  if (sweep.kind === 'fc_search' && sweep.search_state === 'running') return 'running';
  return c.failed > 0 ? 'finished with failures' : 'done';
}

// Particle-steps per second: the sweep's own figure when the server gives one, else the steps
// of finished jobs over the time since submission.
export function sweepRate(sweep, now) {
  if (Number.isFinite(sweep.particle_steps_per_s)) return sweep.particle_steps_per_s;
  const elapsed = now - sweep.created_at;
  return elapsed > 0 && sweep.particle_steps_done > 0 ? sweep.particle_steps_done / elapsed : null;
}

export function progressBar(sweep) {
  const percent = Math.round(sweep.progress * 1000) / 10;
  const c = sweep.counts;
  return el('span', { className: 'progress' },
    el('progress', { max: 1, value: sweep.progress, 'aria-label': `sweep ${sweep.id} progress`, 'data-progress': sweep.progress }),
    ` ${percent}% (${c.done + c.failed + c.cancelled}/${c.total})`);
}

export function sweepListPage(main) {
  const status = el('p', { className: 'status', role: 'status' });
  const body = el('tbody');
  const table = el('table', { className: 'sweeps' },
    el('caption', {}, 'Sweeps, newest first'),
    el('thead', {}, el('tr', {}, ['id', 'name', 'kind', 'state', 'progress', 'particle-steps/s', 'ETA', 'submitted']
      .map((h) => el('th', { scope: 'col' }, h)))),
    body);
  main.replaceChildren(el('h1', {}, 'Sweeps'), status, el('div', { className: 'scroll' }, table));
  return poll(async () => {
    try {
      const answer = await getJson('/v1/sweeps');
      const now = Date.now() / 1000;
      body.replaceChildren(...answer.sweeps.map((s) => el('tr', { 'data-sweep': s.id, 'data-state': sweepState(s) },
        el('td', {}, el('a', { href: `#/sweep/${s.id}` }, String(s.id))),
        el('td', {}, el('a', { href: `#/sweep/${s.id}` }, s.name)),
        el('td', {}, s.kind),
        el('td', {}, sweepState(s)),
        el('td', {}, progressBar(s)),
        el('td', { className: 'num' }, rate(sweepRate(s, now))),
        el('td', { className: 'num' }, s.progress >= 1 ? '–' : duration(s.eta_s)),
        el('td', {}, when(s.created_at)))));
      status.textContent = answer.sweeps.length ? `${answer.sweeps.length} sweep${answer.sweeps.length === 1 ? '' : 's'}; updated ${new Date().toLocaleTimeString()}` : 'No sweeps yet: submit one with jamflow submit or POST /v1/sweeps.';
    } catch (e) {
      status.textContent = `Could not read the sweeps: ${e.message}`;
    }
  }, k_period_ms);
}
