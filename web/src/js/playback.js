// Playback of each model's clip on one shared clock: play / pause, speed, and frames (the clip's
// key times, so frame k shows exactly the k-th frame spa wrote).
import * as THREE from 'three';

export class Playback {
  constructor(models) {
    this.mixers = [];
    this.times = [0];
    this.time = 0;
    this.speed = 1;
    this.playing = true;
    for (const m of models) {
      if (!m.clip) continue;
      const mixer = new THREE.AnimationMixer(m.scene);
      mixer.clipAction(m.clip).play();
      this.mixers.push(mixer);
      const keys = m.clip.tracks.reduce((a, t) => (t.times.length > a.length ? t.times : a), []);
      if (keys.length > this.times.length) this.times = Array.from(keys);
    }
    this.duration = this.times[this.times.length - 1];
    this.apply();
  }
  get frames() { return this.times.length; }
  // The last frame whose time is not after the current time.
  get frame() {
    let k = 0;
    while (k + 1 < this.times.length && this.times[k + 1] <= this.time + 1e-6) k++;
    return k;
  }
  setFrame(k) {
    this.time = this.times[Math.max(0, Math.min(this.times.length - 1, k))];
    this.apply();
  }
  advance(seconds) {
    if (!this.playing || this.duration <= 0) return;
    this.time = (this.time + seconds * this.speed) % this.duration;
    this.apply();
  }
  // A repeating action wraps at its duration, so the last key is shown a hair before it.
  apply() {
    const t = Math.min(this.time, this.duration * (1 - 1e-7));
    for (const m of this.mixers) m.setTime(t);
  }
}
