// Runs the Khronos glTF-Validator on each .glb given; prints "FILE: N errors, M warnings" (and
// the messages) per file; exits 1 when any file has an error or a warning.
import { readFile } from 'node:fs/promises';
import { basename } from 'node:path';
import validator from 'gltf-validator';

let bad = 0;
for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(await readFile(file)), { maxIssues: 50 });
  const { numErrors, numWarnings, messages } = report.issues;
  console.log(`${basename(file)}: ${numErrors} errors, ${numWarnings} warnings, ${report.issues.numInfos} infos`);
  for (const m of messages) console.log(`  ${['error', 'warning', 'info', 'hint'][m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  if (numErrors + numWarnings > 0) bad += 1;
}
process.exit(bad ? 1 : 0);
