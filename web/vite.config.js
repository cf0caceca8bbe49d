import { defineConfig } from 'vite';

// `npm run dev` proxies /api to a server: the mock (`npm run mock`, port 8090) by default,
// or REORIENT_API=http://127.0.0.1:8080 for a real `reorient serve`.
const api = process.env.REORIENT_API || 'http://127.0.0.1:8090';

export default defineConfig({
  base: './',
  server: {
    proxy: {
      '/api': {
        target: api,
        // the server checks Host (DNS rebinding) and the Origin of mutating requests: present
        // the proxied requests as its own
        changeOrigin: true,
        configure: (proxy) => proxy.on('proxyReq', (req) => req.setHeader('Origin', api.replace(/\/$/, ''))),
      },
    },
  },
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2020',
    chunkSizeWarningLimit: 800,
  },
});
