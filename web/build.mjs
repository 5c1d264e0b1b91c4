// Builds dist/: the viewer's own files (src/) and the three.js modules it imports, copied from
// node_modules so the page works offline (no CDN). Written to dist.tmp, then renamed.
import { cpSync, mkdirSync, renameSync, rmSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const three = join(here, 'node_modules', 'three');
const tmp = join(here, 'dist.tmp');
rmSync(tmp, { recursive: true, force: true });
cpSync(join(here, 'src'), tmp, { recursive: true });
mkdirSync(join(tmp, 'vendor'), { recursive: true });
cpSync(join(three, 'build', 'three.module.min.js'), join(tmp, 'vendor', 'three.module.js'));
cpSync(join(three, 'LICENSE'), join(tmp, 'vendor', 'THREE_LICENSE'));
for (const f of ['loaders/GLTFLoader.js', 'controls/OrbitControls.js', 'utils/BufferGeometryUtils.js'])
  cpSync(join(three, 'examples', 'jsm', f), join(tmp, 'vendor', 'addons', f));
rmSync(join(here, 'dist'), { recursive: true, force: true });
renameSync(tmp, join(here, 'dist'));
console.log(`built ${join(here, 'dist')}`);
