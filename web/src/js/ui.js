// The control bar: play / pause, frame slider, speed, part-label mode; it drives a Playback and
// calls onParts(on) when the mode changes.
export function bindControls(playback, { hasParts, onParts }) {
  const $ = (id) => document.getElementById(id);
  const play = $('play'), slider = $('frame'), label = $('frame-label'), speed = $('speed'), parts = $('parts');
  slider.max = String(Math.max(0, playback.frames - 1));
  play.onclick = () => {
    playback.playing = !playback.playing;
    play.textContent = playback.playing ? 'Pause' : 'Play';
  };
  slider.oninput = () => {
    playback.playing = false;
    play.textContent = 'Play';
    playback.setFrame(Number(slider.value));
  };
  speed.onchange = () => { playback.speed = Number(speed.value); };
  parts.disabled = !hasParts;
  parts.onchange = () => onParts(parts.checked);
  return () => {  // per animation frame: keep the slider and label on the shown frame
    const k = playback.frame;
    if (document.activeElement !== slider) slider.value = String(k);
    label.textContent = `${k + 1} / ${playback.frames}`;
  };
}
