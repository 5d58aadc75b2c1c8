// Validates glTF files with the Khronos glTF Validator (npm gltf-validator) and prints, per
// file, one line "FILE: E errors, W warnings, I infos, H hints" followed by every issue
// ("  severity CODE pointer: message"). Exit status 0 when all files were read, 1 otherwise;
// the caller judges the counts. usage: node tests/js/validate.mjs FILE.gltf...
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const kSeverity = ['error', 'warning', 'info', 'hint'];

let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const bytes = new Uint8Array(await readFile(file));
    const report = await validator.validateBytes(bytes, {
      uri: path.basename(file),
      maxIssues: 1000,
      externalResourceFunction: (uri) =>
        readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
          (b) => new Uint8Array(b)),
    });
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
                `${i.numHints} hints`);
    for (const m of i.messages)
      console.log(`  ${kSeverity[m.severity]} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  } catch (e) {
    console.log(`${file}: cannot be validated: ${e}`);
    failed = true;
  }
}
process.exit(failed ? 1 : 0);
