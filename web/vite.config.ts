// Vite build of the browser client. The output folder is given on the command line by
// web/CMakeLists.txt (--outDir <build>/web); the server serves it with index.html as the
// fallback for client-side routes (/stimulus, /supervisor).
import { defineConfig } from "vite";

export default defineConfig({
  root: ".",
  base: "/",
  build: {
    target: "es2022",
    sourcemap: true,
    chunkSizeWarningLimit: 1500, // three.js is bundled on purpose (no CDN at run time)
  },
  server: {
    // `npm run dev` against a local `reach serve` (REACH_DEV_SERVER=http://127.0.0.1:PORT).
    proxy: process.env.REACH_DEV_SERVER
      ? {
          "/api": process.env.REACH_DEV_SERVER,
          "/ws": { target: process.env.REACH_DEV_SERVER, ws: true },
        }
      : {},
  },
});
