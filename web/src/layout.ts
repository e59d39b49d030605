// The stimulation screen of Fig. 2 (method.md §1) on a logical 1920 x 1080 px screen, scaled
// uniformly to the window: the 1060 x 620 px workspace centred, and the 8 stimuli of 210 x 210 px
// in pairs around it (up above, down below, left and right beside it; high brightness first).
import type { Direction, StimulusInfo } from "./proto";

export const SCREEN_W = 1920;
export const SCREEN_H = 1080;
export const STIM = 210;

export interface Rect {
  x: number;
  y: number;
  w: number;
  h: number;
}

export function workspaceRect(wsW: number, wsH: number): Rect {
  return { x: (SCREEN_W - wsW) / 2, y: (SCREEN_H - wsH) / 2, w: wsW, h: wsH };
}

// Top-left corner of a stimulus square, logical px. `second` = the low-brightness one of its pair.
function stimulusOrigin(dir: Direction, second: boolean, ws: Rect): [number, number] {
  const gap = 10;
  const cx = SCREEN_W / 2;
  const cy = SCREEN_H / 2;
  const along = second ? gap / 2 : -gap / 2 - STIM; // pair side by side around the centre line
  switch (dir) {
    case "up":
      return [cx + along, (ws.y - STIM) / 2];
    case "down":
      return [cx + along, ws.y + ws.h + (SCREEN_H - ws.y - ws.h - STIM) / 2];
    case "left":
      return [(ws.x - STIM) / 2, cy + along];
    case "right":
      return [ws.x + ws.w + (SCREEN_W - ws.x - ws.w - STIM) / 2, cy + along];
  }
}

export function stimulusRects(stimuli: StimulusInfo[], ws: Rect): Rect[] {
  return stimuli.map((s) => {
    const [x, y] = stimulusOrigin(s.direction, s.index % 2 === 1, ws);
    return { x, y, w: STIM, h: STIM };
  });
}

export function hit(r: Rect, x: number, y: number): boolean {
  return x >= r.x && x < r.x + r.w && y >= r.y && y < r.y + r.h;
}

// Uniform scale and offset that fit the logical screen into a w x h viewport (letterboxed).
export interface Fit {
  scale: number;
  ox: number;
  oy: number;
}
export function fit(w: number, h: number): Fit {
  const scale = Math.min(w / SCREEN_W, h / SCREEN_H);
  return { scale, ox: (w - SCREEN_W * scale) / 2, oy: (h - SCREEN_H * scale) / 2 };
}
