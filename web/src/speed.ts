// The speed function of eq. 9 as method.md §6 fixes it: an S-shaped cubic through
// (-1, v_l), (sigma, v_m), (1, v_h), flat around sigma. d in [-1, 1], px/s.
export const V_LOW = 18;
export const V_HIGH = 36;

export function speedOfD(d: number, sigma: number, vl = V_LOW, vh = V_HIGH): number {
  const vm = (vl + vh) / 2;
  if (d < sigma) return vm + (vl - vm) * ((sigma - d) / (sigma + 1)) ** 3;
  if (d > sigma) return vm + (vh - vm) * ((d - sigma) / (1 - sigma)) ** 3;
  return vm;
}
