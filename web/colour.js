// HSL helpers matching the server's colour filters: hue [deg] 0–360 (lo > hi wraps), s, l in 0–1.

/// @param out array receiving [h deg, s, l]
export function rgbToHsl(r, g, b, out = [0, 0, 0]) {
  r /= 255; g /= 255; b /= 255;
  const max = Math.max(r, g, b), min = Math.min(r, g, b);
  const l = (max + min) / 2;
  let h = 0, s = 0;
  const d = max - min;
  if (d > 1e-9) {
    s = d / (1 - Math.abs(2 * l - 1));
    if (max === r) h = 60 * (((g - b) / d) % 6);
    else if (max === g) h = 60 * ((b - r) / d + 2);
    else h = 60 * ((r - g) / d + 4);
    if (h < 0) h += 360;
  }
  out[0] = h; out[1] = s; out[2] = l;
  return out;
}

export function hslPasses(f, [h, s, l]) {
  const [hl, hh] = f.hue;
  const hueOk = hl <= hh ? h >= hl && h <= hh : h >= hl || h <= hh;
  return hueOk && s >= f.saturation[0] && s <= f.saturation[1] && l >= f.lightness[0] && l <= f.lightness[1];
}

/// CSS colour showing the middle of a filter's ranges (swatches).
export function filterSwatch(f) {
  const [hl, hh] = f.hue;
  const h = hl <= hh ? (hl + hh) / 2 : ((hl + hh + 360) / 2) % 360;
  const s = (f.saturation[0] + f.saturation[1]) / 2, l = (f.lightness[0] + f.lightness[1]) / 2;
  return `hsl(${h.toFixed(0)} ${(s * 100).toFixed(0)}% ${(l * 100).toFixed(0)}%)`;
}
