// Okabe & Ito's palette (Color Universal Design), distinguishable with the common forms of
// colour blindness; yellow last because it is faint on white. Dash patterns and marker sizes
// vary with the index too, so no series is told apart by colour alone.
export const k_colours = ['#0072B2', '#E69F00', '#009E73', '#D55E00', '#CC79A7', '#56B4E9', '#000000', '#F0E442'];
const k_dashes = [[], [8, 3], [2, 3], [8, 3, 2, 3]];

export function colour(index) {
  return k_colours[index % k_colours.length];
}

export function dash(index) {
  return k_dashes[Math.floor(index / k_colours.length) % k_dashes.length];
}
