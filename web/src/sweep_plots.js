// The paper's figures of one sweep as plot specs (plot.js), each from the endpoint the CLI
// draws it from: Q(f) from /flux, P(phi0) from /pressure, f_c(phi0) from /fc, both collapses
// from /collapse, and the f_c bracket job by job from /jobs.
import { num, pairLabel } from './format.js';

const k_flux_unit = 'Q [√(m0 k)]';
const k_force_unit = 'f [k d0/m0]';

const hLabel = (H) => `H = ${num(H, 4)}`;
const errorBand = (y, err) => (Number.isFinite(err) && err > 0 ? [y - err, y + err] : [null, null]);
const pairKey = (phi0, H) => `${phi0}|${H}`;

// Colour per (phi0, H) pair, shared by every figure of the page.
export function pairColours(flux, fc) {
  const keys = new Map();
  const add = (phi0, H) => { const k = pairKey(phi0, H); if (!keys.has(k)) keys.set(k, keys.size); };
  for (const s of flux?.series ?? []) add(s.phi0, s.H);
  for (const s of fc?.series ?? []) add(s.phi0, s.H);
  return (phi0, H) => keys.get(pairKey(phi0, H)) ?? keys.size;
}

export function fluxFigure(id, flux, colourOf) {
  const series = [];
  let fMin = Infinity;
  let fMax = -Infinity;
  for (const s of flux.series) {
    series.push({
      label: pairLabel(s.phi0, s.H),
      style: 'linepoints',
      colourIndex: colourOf(s.phi0, s.H),
      points: s.points.map((p) => [p.f, p.Q, ...errorBand(p.Q, p.Q_err)]),
    });
    for (const p of s.points) { fMin = Math.min(fMin, p.f); fMax = Math.max(fMax, p.f); }
  }
  const heights = [...new Set(flux.series.map((s) => s.H))];
  heights.forEach((H, k) => {
    const threshold = flux.series.find((s) => s.H === H).Q_threshold;
    if (fMax > fMin) {
      series.push({ label: `Q_th = 1e-4 H², ${hLabel(H)}`, style: 'dashed', colourIndex: 6 + 8 * k, points: [[fMin, threshold], [fMax, threshold]] });
    }
  });
  return {
    id: 'flux', title: 'Mass flux Q against the force f', xLabel: k_force_unit, yLabel: k_flux_unit,
    xLog: true, yLog: true, columns: ['f', 'Q'], series, csvName: `sweep-${id}-flux`,
    caption: 'Error bars: one standard error of Q (block averages). Dashed: the flow threshold Q_th.',
    sources: [{ href: `/v1/sweeps/${id}/flux`, label: 'JSON /flux' }],
  };
}

export function pressureFigure(id, pressure) {
  const series = pressure.series.map((s, k) => ({
    label: hLabel(s.H),
    style: 'points',
    colourIndex: k,
    points: s.points.map((p) => [p.phi0, p.P, ...errorBand(p.P, p.P_err)]),
  }));
  // One fitted curve P = B x + C x² (x = φ0 − φc; C = 0 for the line model) per H, in its points'
  // colour, from φc over the φ0 range it was fitted on: each channel jams at its own φc (the
  // finite-size shift), so a single curve through all H would pass through none of them.
  const vlines = [];
  const source = pressure.source === 'arrested' ? 'arrested f = 0 runs' : 'static Π (FIRE-relaxed packing)';
  let caption = `f = 0 points, P from the ${source}; φ0 is the realised packing fraction.`;
  pressure.series.forEach((s, k) => {
    const fit = s.fit;
    if (!fit?.ok) return;
    const hi = fit.range?.max ?? fit.phi_c;
    const C = fit.C ?? 0;
    const curve = Array.from({ length: 17 }, (_, i) => {
      const x = ((hi - fit.phi_c) * i) / 16;
      return [fit.phi_c + x, fit.B * x + C * x * x];
    });
    series.push({
      label: `fit ${hLabel(s.H)}: φc = ${num(fit.phi_c, 4)} ± ${num(fit.phi_c_err, 2)}`,
      style: 'dashed',
      colourIndex: k,
      points: curve,
    });
    const interval = fit.phi_c_interval95 ? ` (95 %: ${num(fit.phi_c_interval95.low, 4)} to ${num(fit.phi_c_interval95.high, 4)})` : '';
    caption += ` ${hLabel(s.H)}: fit φc = ${num(fit.phi_c, 4)} ± ${num(fit.phi_c_err, 2)}${interval}, B = ${num(fit.B, 3)} (slope at φc)` +
      (s.threshold?.phi_c != null ? `, threshold rule φc = ${num(s.threshold.phi_c, 4)}.` : '.');
  });
  const finite = pressure.finite_size;
  if (finite?.ok) {
    vlines.push({ x: finite.phi_c_inf, label: `φc(∞) = ${num(finite.phi_c_inf, 4)}` });
    caption += ` φc(H) = φc(∞) − c/H over ${finite.channels.length} H: φc(∞) = ${num(finite.phi_c_inf, 4)} ± ` +
      `${num(finite.phi_c_inf_err, 2)} (95 %: ${num(finite.interval95.low, 4)} to ${num(finite.interval95.high, 4)}).`;
  }
  if (pressure.moving?.length) caption += ` ${pressure.moving.length} f = 0 runs still moving at their end are left out.`;
  return {
    id: 'pressure', title: 'Pressure P at f = 0 against φ0', xLabel: 'φ0 (realised)', yLabel: 'P [f0/d0]',
    xLog: false, yLog: false, columns: ['phi0', 'P'], series, vlines, caption, csvName: `sweep-${id}-pressure`,
    sources: [{ href: `/v1/sweeps/${id}/pressure`, label: 'JSON /pressure' }],
  };
}

export function fcFigure(id, fc) {
  const byH = new Map();
  let unbracketed = 0;
  for (const s of fc.series) {
    if (s.state !== 'bracketed') { unbracketed++; continue; }
    if (!byH.has(s.H)) byH.set(s.H, []);
    byH.get(s.H).push([s.phi0, s.f_c, s.f_low, s.f_high]);
  }
  const series = [...byH.entries()].map(([H, points], k) => ({
    label: hLabel(H), style: 'linepoints', colourIndex: k, points: points.sort((a, b) => a[0] - b[0]),
  }));
  return {
    id: 'fc', title: 'Critical force f_c against φ0', xLabel: 'φ0', yLabel: 'f_c [k d0/m0]',
    xLog: false, yLog: true, columns: ['phi0', 'f_c'], series, csvName: `sweep-${id}-fc`,
    caption: `f_c = the smallest f with Q > 1e-4 H²; error bars span the bracket [f_low, f_high].${unbracketed ? ` ${unbracketed} (φ0, H) not bracketed yet.` : ''}`,
    sources: [{ href: `/v1/sweeps/${id}/fc`, label: 'JSON /fc' }],
    empty: 'No (φ0, H) has its f_c bracketed yet.',
  };
}

const qualityText = (q) => (q?.rms_log_scatter == null ? 'collapse quality: no two curves overlap yet'
  : `collapse quality: rms log scatter ${num(q.rms_log_scatter, 3)} over ${q.comparisons} comparisons (0 is a perfect collapse)`);

// The phi_c a collapse scaled with: each H's own fit (the server's default), or one for every H.
function phiCText(collapse) {
  if (collapse.phi_c_per_H?.length) {
    return `φc per H: ${collapse.phi_c_per_H.map((e) => `${hLabel(e.H)} ${num(e.phi_c, 4)}`).join(', ')}`;
  }
  return `φc = ${num(collapse.phi_c, 4)} (${collapse.phi_c_source})`;
}

export function fcCollapseFigure(id, collapse, query) {
  const t = collapse.fc_scaling;
  const byH = new Map();
  for (const r of t.rows) {
    if (!byH.has(r.H)) byH.set(r.H, []);
    byH.get(r.H).push([r.phi0_minus_phi_c, r.fc_H]);
  }
  const series = [...byH.entries()].map(([H, points], k) => ({ label: hLabel(H), style: 'points', colourIndex: k, points }));
  const xs = t.rows.map((r) => r.phi0_minus_phi_c).filter((x) => x > 0);
  if (Number.isFinite(t.F_slope) && xs.length) {
    const lo = Math.min(...xs);
    const hi = Math.max(...xs);
    series.push({ label: `F(ξ) = ${num(t.F_slope, 3)} ξ`, style: 'dashed', colourIndex: 6, points: [[lo, t.F_slope * lo], [hi, t.F_slope * hi]] });
  }
  const mu = t.mu_s?.mean != null ? ` μ_s = ${num(t.mu_s.mean, 3)} ± ${num(t.mu_s.std, 2)}.` : '';
  return {
    id: 'fc-collapse', title: `f_c collapse (Eq. scaling_fc), ${phiCText(collapse)}`,
    xLabel: 'φ0 − φc', yLabel: 'f_c H [k d0²/m0]', xLog: true, yLog: true, columns: ['phi0_minus_phi_c', 'fc_H'],
    series, csvName: `sweep-${id}-fc-collapse`, caption: `${qualityText(t.quality)}.${mu}`,
    sources: [{ href: `/v1/sweeps/${id}/collapse${query}`, label: 'JSON /collapse' }],
    empty: 'No bracketed f_c above φc yet.',
    quality: t.quality?.rms_log_scatter ?? null,
  };
}

export function fluxCollapseFigure(id, collapse, query, colourOf) {
  const t = collapse.flux_scaling;
  const groups = new Map();
  for (const r of t.rows) {
    const key = pairKey(r.phi0_requested, r.H);
    if (!groups.has(key)) groups.set(key, { phi0: r.phi0_requested, H: r.H, points: [] });
    groups.get(key).points.push([r.x, r.y]);
  }
  const series = [...groups.values()].map((g) => ({
    label: pairLabel(g.phi0, g.H), style: 'points', colourIndex: colourOf(g.phi0, g.H), points: g.points,
  }));
  const onset = t.onset_fit;
  if (onset?.ok && onset.beta > 0) {
    const xs = t.rows.map((r) => r.x).filter((x) => x > 1 / onset.beta);
    if (xs.length) {
      const lo = Math.max(Math.min(...xs), 1.001 / onset.beta);
      const hi = Math.max(...xs);
      const curve = [];
      for (let i = 0; i < 40; i++) {
        const x = lo * (hi / lo) ** (i / 39);
        curve.push([x, onset.alpha * (onset.beta * x - 1) ** 2]);
      }
      series.push({ label: `α (β x − 1)², α = ${num(onset.alpha, 3)}, β = ${num(onset.beta, 3)}`, style: 'dashed', colourIndex: 6, points: curve });
    }
  }
  return {
    id: 'flux-collapse', title: `Flux collapse (Eq. scaling), ${phiCText(collapse)}`,
    xLabel: 'x = f H / (φ0 − φc)', yLabel: 'y = Q / (H² √(φ0 − φc))', xLog: true, yLog: true, columns: ['x', 'y'],
    series, csvName: `sweep-${id}-flux-collapse`,
    caption: `${qualityText(t.quality)}.${onset?.ok ? '' : ` Onset fit: ${onset?.reason || 'not fitted'}.`}`,
    sources: [{ href: `/v1/sweeps/${id}/collapse${query}`, label: 'JSON /collapse' }],
    quality: t.quality?.rms_log_scatter ?? null,
  };
}

// The f_c bracket of each (phi0, H) after each of its finished forced jobs, in job order:
// f_high = the smallest f with Q > Q_th so far, f_low = the largest f below it with Q <= Q_th
// (the /fc rule applied to the first n jobs). Drawn as the bracket's geometric centre with the
// bracket as error bar; a one-sided bracket shows its known end.
export function bracketHistory(jobs) {
  const bySeries = new Map();
  for (const j of [...jobs].sort((a, b) => a.job_id - b.job_id)) {
    if (!(j.f > 0) || j.state !== 'done' || j.Q === null || j.status === 'unstable') continue;
    const key = pairKey(j.phi0, j.H);
    if (!bySeries.has(key)) bySeries.set(key, { phi0: j.phi0, H: j.H, seen: [], steps: [] });
    const s = bySeries.get(key);
    s.seen.push(j);
    const threshold = 1e-4 * j.H * j.H;
    const flowing = s.seen.filter((p) => p.Q > threshold).map((p) => p.f);
    const high = flowing.length ? Math.min(...flowing) : null;
    const below = s.seen.filter((p) => p.Q <= threshold && (high === null || p.f < high)).map((p) => p.f);
    const low = below.length ? Math.max(...below) : null;
    s.steps.push({ job: j.job_id, n: s.seen.length, low, high });
  }
  return [...bySeries.values()];
}

export function bracketFigure(id, jobs, colourOf) {
  const series = bracketHistory(jobs).map((s) => ({
    label: pairLabel(s.phi0, s.H),
    style: 'linepoints',
    colourIndex: colourOf(s.phi0, s.H),
    points: s.steps.filter((t) => t.low !== null || t.high !== null).map((t) => [
      t.n, t.low !== null && t.high !== null ? Math.sqrt(t.low * t.high) : (t.high ?? t.low), t.low, t.high]),
  }));
  return {
    id: 'bracket', title: 'f_c bracket job by job', xLabel: 'finished forced jobs of the (φ0, H)', yLabel: 'f [k d0/m0]',
    xLog: false, yLog: true, columns: ['jobs', 'f_bracket_centre'], series, csvName: `sweep-${id}-bracket`,
    caption: 'After each finished job (in job order) the bracket [f_low, f_high] of the Q > 1e-4 H² rule; the marker is its geometric centre, or its one known end.',
    sources: [{ href: `/v1/sweeps/${id}/jobs`, label: 'JSON /jobs' }, { href: `/v1/sweeps/${id}/fc`, label: 'JSON /fc' }],
  };
}

// An f50 search (fc_search method f50): every run's side against f (1 above Q_th, 0 below), the
// fitted band P(flow | f) = 1/(1 + exp(-(ln f - ln f_c)/w)) dashed, and f_c's 95 % interval as a
// bar at P = 1/2.
export function f50Figure(id, search, colourOf) {
  const series = [];
  for (const s of search.series) {
    const label = pairLabel(s.phi0, s.H);
    const colourIndex = colourOf(s.phi0, s.H);
    const answered = s.samples.filter((r) => r.side !== null);
    // Runs at the same force are drawn side by side, 0.5 % apart in f (one point each).
    const repeats = new Map();
    const sides = answered.map((r) => {
      const key = `${r.f} ${r.side}`;
      const k = repeats.get(key) ?? 0;
      repeats.set(key, k + 1);
      return [r.f * (1 + 0.005 * k), r.side === 'above' ? 1 : 0];
    });
    series.push({ label: `${label} runs`, style: 'points', colourIndex, points: sides });
    if (s.f_c == null || s.w == null || answered.length === 0) continue;
    const fs = answered.map((r) => r.f);
    const lo = Math.min(...fs, s.ci_low) / 1.2, hi = Math.max(...fs, s.ci_high) * 1.2;
    const band = [];
    for (let k = 0; k <= 60; k++) {
      const f = lo * (hi / lo) ** (k / 60);
      band.push([f, 1 / (1 + Math.exp(-Math.log(f / s.f_c) / s.w))]);
    }
    series.push({ label: `${label} band`, style: 'dashed', colourIndex, points: band });
    series.push({ label: `${label} f_c`, style: 'points', colourIndex, points: [[s.f_c, 0.5]] });
    series.push({ label: `${label} 95 %`, style: 'line', colourIndex, points: [[s.ci_low, 0.5], [s.ci_high, 0.5]] });
  }
  return {
    id: 'f50', title: 'f_c search: every run\'s side against f', xLabel: 'f [k d0/m0]', yLabel: 'flows (1) or not (0)',
    xLog: true, yLog: false, columns: ['f', 'side'], series, csvName: `sweep-${id}-f50`,
    caption: 'Each run on its own seed: 1 when its steady Q is above 1e-4 H², 0 below. Runs at one force stand 0.5 % apart. Dashed: the fitted band; the marker at 1/2 is f_c, the bar through it its 95 % interval.',
    sources: [{ href: `/v1/sweeps/${id}/fc`, label: 'JSON /fc' }],
    empty: 'No run of the search has answered yet.',
  };
}
